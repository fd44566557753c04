#include "capture/vicon_client.h"
#include "deform/foo.h"
#include "core/detail/kernels.h"
