#include "core/take.h"
#include "synth/units.h"
#include "viewer/draw.h"
