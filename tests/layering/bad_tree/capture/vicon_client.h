#pragma once
#include "core/take.h"
