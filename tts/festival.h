#pragma once
#include <map>
#include <string>
#include <vector>

#include "core/take.h"

namespace mofrag::tts {

/// What Festival says for a text: phones with end times, words, and the waveform.
struct Utterance {
    std::string text;
    std::vector<PhoneSegment> phones;  ///< Festival phone names (radio/mrpa set of the voice), s
    std::vector<WordSegment> words;    ///< Festival's words (numbers already expanded), s
    Audio audio;                       ///< mono at the voice's rate (16 kHz kal_diphone, 32 kHz cmu_us_slt_arctic_hts); empty if not asked for
    std::string log;                   ///< what Festival printed while speaking (warnings), may be empty
    /// Words changed to be spoken (accents folded, characters dropped; see speakable_text).
    std::vector<std::string> warnings;
    /// End of the last phone, s (equals audio.duration_s() to the sample when audio was made).
    double duration_s() const { return phones.empty() ? 0.0 : phones.back().end_s; }
};

struct SpeakOptions {
    double duration_stretch = 1.0;  ///< Festival's Duration_Stretch: > 1 speaks slower; in (0.2, 5]
                                    ///< (for HTS voices, which ignore it, the engine's speed 1/stretch)
    bool audio = true;              ///< synthesise the waveform (false: phones and timing only)
    /// Festival voice (what `(voice_NAME)` loads): "kal_diphone" (festvox-kallpc16k, the
    /// default and the built-in corpus's voice) or e.g. "cmu_us_slt_arctic_hts"
    /// (festvox-us-slt-hts). Letters, digits and '_' only. Both use the radio phone set.
    std::string voice = "kal_diphone";
    /// Extra lexicon entries for this call: word (lower case) → Festival phones of the voice's
    /// phone set (e.g. "zyzzlex" → {"z","ih","z","l","eh","k","s"}), added to the voice's
    /// lexicon as one stressed syllable before speaking (they stay for later calls).
    std::map<std::string, std::vector<std::string>> pronunciations;
    bool valid(std::string* why) const;
};

/// Festival (libFestival, voice options.voice, kal_diphone by default) run in-process. Festival is a process-wide
/// singleton: speak() serialises callers with a mutex. Unknown words go through Festival's
/// letter-to-sound rules. The text (UTF-8) goes through speakable_text() first: UsageError for
/// invalid UTF-8, folded letters and dropped characters in Utterance::warnings; `text` keeps
/// the text as given. Throws mofrag::Error if Festival cannot speak the text.
/// Phones start and end with the silence "pau"; phones tile [0, duration] without gaps; the
/// final pause is stretched (or the audio zero-padded) so the last phone ends exactly at the
/// end of the audio. Festival's own console output is captured into Utterance::log.
Utterance speak(const std::string& text, const SpeakOptions& options = {});

/// Festival's phone sequence for a text (what speak() would put in Utterance::phones),
/// without synthesising audio.
std::vector<std::string> phones_for(const std::string& text);

/// Every phone name of the voice's phone set (radio set for kal_diphone), in Festival's order,
/// including the silence "pau".
std::vector<std::string> phone_set();

/// Whether Festival's lexicon of `voice` holds `word` (lower case) itself, not only through its
/// letter-to-sound rules (Festival's lex.lookup_all). Throws mofrag::Error if the voice does not load.
bool in_lexicon(const std::string& word, const std::string& voice = "kal_diphone");

/// Name of the silence phone of the voice's phone set ("pau").
std::string silence_phone();

}  // namespace mofrag::tts
