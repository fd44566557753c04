#include "capture/vicon_client.h"
#include "deform/foo.h"
