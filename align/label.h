#pragma once
// Phone and word labels for a recording of a known prompt. Festival gives the prompt's words
// (numbers spelled out) and its pronunciations; then, by default (Aligner::Hmm):
//  1. PocketSphinx's US English acoustic model (trained on real speech) is forced onto the
//     prompt's phones: a JSGF grammar of the words in order, each word one of its
//     pronunciations (Festival's and the CMU dictionary's variants), every phone a token,
//     optional silence between tokens; 10 ms frames;
//  2. boundaries are averaged over decodes at two offsets within a frame (finer than 10 ms);
//  3. the warp below is the second opinion: a recording as close to Festival's rendering as
//     Festival's own voice takes the warp's boundaries, which follow it more closely.
// Or (Aligner::Synthesis, alignment by synthesis):
//  1. Festival renders the prompt (tts::speak, options.voice) with known phone times;
//  2. PocketSphinx, forced onto the prompt's words by a JSGF grammar, finds the words in the
//     recording;
//  3. dynamic time warping of SphinxBase MFCCs (5 ms frames) of the rendering against the
//     recording, kept within options.word_slack_s of PocketSphinx's word boundaries, carries
//     every Festival phone boundary into the recording.
// Either way the take is scored (forced word alignment against a free phone-loop decode, per
// word) and flagged when its audio does not match the prompt.
#include <filesystem>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "core/error.h"
#include "core/take.h"

namespace mofrag::align {

/// A word of the prompt that neither the CMU dictionary nor Festival's lexicon holds and no
/// pronunciation was given for. what(): one line naming it and how to give its pronunciation.
class UnknownWordError : public Error {
public:
    explicit UnknownWordError(const std::string& word);
    const std::string& word() const { return word_; }

private:
    std::string word_;
};

/// Word → phones (Festival radio names, or ARPAbet with optional stress digits; one set per
/// entry), from `--lexicon` files.
using Lexicon = std::map<std::string, std::vector<std::string>>;

/// Reads a lexicon file: one `word PHONE PHONE …` per line (word case-insensitive; phones in
/// ARPAbet as the CMU dictionary writes them, e.g. `zyzzlex Z IH1 Z L EH0 K S`, or Festival's
/// radio names, e.g. `zyzzlex z ih z l eh k s`); blank lines and lines starting with `#` or
/// `;;` are skipped. UTF-8 (a byte-order mark at the start is skipped). Throws FormatError
/// with the file and line for a byte that is not UTF-8, a word Festival cannot take (letters,
/// digits, ' - . only), an unknown phone, a word without phones or with more than
/// kMaxLexiconPhones, IoError if the file cannot be read.
Lexicon read_lexicon(const std::filesystem::path& path);

/// Most phones one lexicon entry may have. The longest English words have about 45; an entry
/// far beyond that is a broken file, and labelling with it costs time that grows faster than
/// its length (40,000 phones: 43 s).
constexpr std::size_t kMaxLexiconPhones = 200;

/// How phone boundaries are found.
enum class Aligner {
    Hmm,        ///< PocketSphinx's acoustic model forced onto the prompt's phones (the default)
    Synthesis,  ///< Festival's rendering of the prompt time-warped onto the recording
};
/// "hmm" or "synth".
const char* aligner_name(Aligner a);
/// Aligner for "hmm" or "synth"; std::nullopt for any other name.
std::optional<Aligner> aligner_from_name(const std::string& name);

struct LabelOptions {
    Aligner aligner = Aligner::Hmm;     ///< how phone boundaries are found
    /// Aligner::Hmm: decodes at this many offsets within one frame, boundaries averaged over
    /// the decodes that agree on the phones (1–4; 2 halves the frame grid's quantisation).
    int hmm_shifts = 2;
    /// Aligner::Hmm: move each boundary to the strongest spectral change within
    /// refine_radius_s of it, s; 0 (the default) keeps the decoder's boundaries (on the
    /// benchmark's recordings the spectral peak was no closer to the published labels).
    double refine_radius_s = 0;
    /// Aligner::Hmm: decoder frames per second, 100 (the model's) or 200 (5 ms frames).
    int hmm_frame_rate = 100;
    /// Aligner::Hmm: a recording closer than this to Festival's rendering of the prompt (mean
    /// MFCC distance along the warp) is Festival's own voice, and its phones come from the
    /// warp instead (0: never). Festival's voices score 1.8–3.05 against themselves (the top
    /// with −60 dBFS noise and padded silence); real speakers 3.4 (slt against the HTS voice
    /// built from her) to 4.8 — a narrow margin at the top.
    double same_voice_dtw_cost = 3.2;
    std::string voice = "kal_diphone";  ///< Festival voice (words, pronunciations; the reference rendering of Aligner::Synthesis)
    Lexicon lexicon;                    ///< pronunciations for words the dictionaries lack (or to override Festival's)
    double word_slack_s = 0.06;         ///< how far phone boundaries may move past PocketSphinx's word boundaries, s
    /// Flag when the worst word's score (acoustic log-likelihood per 10 ms frame of the
    /// forced alignment minus the free phone loop's over the same frames; a word shorter than
    /// 300 ms is scored with its neighbours up to 300 ms) is below this.
    double min_word_score = -2.0;
    /// Flag when the whole take's score (same measure over all the prompt's words) is below this.
    double min_score = -0.5;
    /// Flag when less than this share of the recording's speech (frames within 30 dB of the
    /// loudest) lies inside the aligned words (speech before, after or between them that the
    /// prompt does not account for).
    double min_speech_coverage = 0.85;
    bool valid(std::string* why) const;
};

/// Labels of one recording.
struct Alignment {
    std::string text;                     ///< the prompt as given
    std::vector<PhoneSegment> phones;     ///< Festival phone names, s on the recording's clock; tile [0, duration]
    std::vector<WordSegment> words;       ///< Festival's words (numbers spelled out), s
    double duration_s = 0;                ///< length of the recording, s
    double score = 0;                     ///< forced vs free log-likelihood per frame over the words (≤ ~0; higher is better)
    double worst_word_score = 0;          ///< the same for the worst word
    std::string worst_word;               ///< which word that is
    double speech_coverage = 0;           ///< share of speech frames inside the aligned words, [0, 1]
    double dtw_cost = 0;                  ///< mean MFCC distance along the warp path onto Festival's rendering
    std::string aligner;                  ///< aligner_name of the aligner that gave the phones
    bool flagged = false;                 ///< the audio does not match the prompt (keep the take out of the corpus)
    std::string reason;                   ///< why it is flagged, one line; empty when not flagged
    std::string voice;                    ///< Festival voice of the reference
    std::vector<std::string> warnings;    ///< e.g. Festival's text folding, words pronounced from the lexicon option
};

/// Labels `audio` (any rate and channel count) as a reading of `text`. A recording that is
/// empty, silent, or does not match the prompt comes back flagged with a reason (phones and
/// words empty when there is nothing to align, else the best alignment found). Throws
/// UsageError for a blank text or bad options, UnknownWordError for a word no dictionary
/// holds, mofrag::Error if Festival or PocketSphinx cannot run. Thread-safe (serialised).
Alignment label(const Audio& audio, const std::string& text, const LabelOptions& options = {});

/// The label file's JSON: text, voice, aligner, duration_s, score, worst_word_score, worst_word,
/// speech_coverage, dtw_cost, flagged, reason, warnings, phones and words
/// (arrays of {label, start_s, end_s}).
nlohmann::json label_json(const Alignment& a);

/// Files write_label writes for a take `dir/NAME.wav`.
struct LabelFiles {
    std::filesystem::path textgrid;  ///< dir/NAME.TextGrid (tiers "phones" and "words")
    std::filesystem::path json;      ///< dir/NAME.label.json
};
/// Where the labels of take `take` (any extension) go: beside it, same stem.
LabelFiles label_files(const std::filesystem::path& take);
/// Writes the TextGrid (only when there are phones) and the label JSON (always) to `files`.
/// Throws IoError.
void write_label(const LabelFiles& files, const Alignment& a);

/// Labels the recording `wav` of `text` and writes its labels beside it (label_files(wav)).
/// Throws what read_wav, label and write_label throw.
Alignment label_take(const std::filesystem::path& wav, const std::string& text, const LabelOptions& options = {});

}  // namespace mofrag::align
