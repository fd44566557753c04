#pragma once
// PocketSphinx (libpocketsphinx, the US English model and CMU dictionary of pocketsphinx-en-us)
// in process: the prompt forced on the recording through a JSGF grammar, and a free phone-loop
// decode of the same audio as the yardstick for the forced one's likelihood.
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

namespace mofrag::align {

/// One decoded segment: a word of the prompt, a phone of the phone loop, or a filler
/// ("<sil>", "<s>", "</s>", "[NOISE]"). Frames are 10 ms: [first_frame, last_frame] inclusive.
struct DecodedSegment {
    std::string label;
    int first_frame = 0;
    int last_frame = 0;
    double acoustic = 0;  ///< acoustic log-likelihood of the segment (natural log)
};

/// What one decode found.
struct Decode {
    bool complete = false;                 ///< the decoder reached the end of the grammar
    std::vector<DecodedSegment> segments;  ///< in time order
    int frames = 0;                        ///< 10 ms frames decoded
};

/// Paths of the acoustic model and dictionary used (Debian's pocketsphinx-en-us).
struct SphinxModel {
    std::string hmm;   ///< acoustic model folder
    std::string dict;  ///< pronunciation dictionary
    std::string phone_lm;  ///< phone language model of the phone loop
};
/// The installed model; throws mofrag::Error naming the missing file.
SphinxModel sphinx_model();

/// ARPAbet pronunciation (no stress digits) of `word` in the CMU dictionary, or std::nullopt.
std::optional<std::vector<std::string>> cmu_pronunciation(const std::string& word);

/// Every pronunciation of `word` in the CMU dictionary (`word`, `word(2)`, …), ARPAbet without
/// stress digits, in the dictionary's order; empty when the dictionary lacks the word.
std::vector<std::vector<std::string>> cmu_pronunciations(const std::string& word);

/// Forced alignment of `words` (lower case, each in the CMU dictionary or in `extra`) on
/// mono 16 kHz PCM: the grammar is exactly the word sequence, with optional silences and
/// fillers between words. extra: pronunciations (ARPAbet) for words the dictionary lacks.
/// Serialised process-wide (one decoder). Throws mofrag::Error if PocketSphinx fails to start.
Decode forced_alignment(const std::vector<std::int16_t>& pcm, const std::vector<std::string>& words,
                        const std::vector<std::pair<std::string, std::vector<std::string>>>& extra = {});

/// Pronunciation alternatives of one word: ARPAbet phones (no stress digits), ≥ 1 alternative.
using WordPronunciations = std::vector<std::vector<std::string>>;

/// Phone-level forced alignment on mono 16 kHz PCM: the grammar is the words in order, each
/// one of its alternatives, every phone a token of its own (so the decoder keeps cross-word
/// triphones and reports each phone's frames), with optional silences and fillers between
/// tokens. Segments are labelled with the ARPAbet phone ("AH"), "<sil>" or a filler; frames
/// are 1/frame_rate s (100: the model's 10 ms; 200 runs the front end at 5 ms). Decode::complete
/// is false when the decoder found no path through the grammar. Serialised process-wide.
/// Throws mofrag::Error if PocketSphinx fails to start or rejects the grammar.
Decode phone_alignment(const std::vector<std::int16_t>& pcm, const std::vector<WordPronunciations>& words,
                       int frame_rate = 100);

/// Free decode with the phone loop (PocketSphinx's allphone search with the model's phone
/// language model): the best acoustic path any phone sequence gives.
Decode phone_loop(const std::vector<std::int16_t>& pcm);

}  // namespace mofrag::align
