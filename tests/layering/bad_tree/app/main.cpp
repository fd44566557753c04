#include "capture/vicon_client.h"
#include "synth/units.h"
#include "live/session.h"
#include "viewer/draw.h"
