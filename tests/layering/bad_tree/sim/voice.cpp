#include "sim/voice.h"
#include "tts/festival.h"
#include "replay/wav.h"
  #  include "live/session.h"
