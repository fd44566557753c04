#pragma once
#include <string>
#include <vector>

#include "core/take.h"

namespace mofrag::tts {

/// What Festival says for a text: phones with end times, words, and the waveform.
struct Utterance {
    std::string text;
    std::vector<PhoneSegment> phones;  ///< Festival phone names (radio/mrpa set of the voice), s
    std::vector<WordSegment> words;
    Audio audio;                       ///< 16 kHz mono for festvox-kallpc16k
};

struct SpeakOptions {
    double duration_stretch = 1.0;  ///< Festival's Duration_Stretch: > 1 speaks slower
    bool audio = true;              ///< synthesise the waveform (false: phones and timing only)
    bool valid(std::string* why) const;
};

/// Festival (libFestival, voice kal_diphone) run in-process. Festival is a process-wide
/// singleton: speak() serialises callers with a mutex. Unknown words go through Festival's
/// letter-to-sound rules. Throws mofrag::Error if Festival cannot speak the text.
Utterance speak(const std::string& text, const SpeakOptions& options = {});

}  // namespace mofrag::tts
