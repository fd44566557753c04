#include "deform/foo.h"

#include "core/take.h"
#include "nlohmann/json.hpp"
// #include "capture/vicon_client.h" in a comment is not a directive: only line starts count
#include <capture/angle_brackets_are_not_checked.h>

#include "capture/vicon_client.h"
