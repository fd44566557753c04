#pragma once
// Text as Festival can speak it. Festival's tokenizer knows ASCII only and drops every other
// byte, so "café" would be spoken as "caf": accented Latin letters are folded to their ASCII
// base letters first, typographic punctuation to its ASCII form, and anything else that would
// be lost is reported.
#include <cstddef>
#include <optional>
#include <string>
#include <vector>

namespace mofrag::tts {

/// Byte offset of the first byte of `text` that does not start a well-formed UTF-8 sequence
/// (overlong forms, surrogates and code points above U+10FFFF are malformed), or std::nullopt.
std::optional<std::size_t> invalid_utf8_offset(const std::string& text);

/// `text` (UTF-8) folded to ASCII for Festival, with one warning per word that changed.
struct SpeakableText {
    std::string ascii;                  ///< what Festival is given
    std::vector<std::string> warnings;  ///< e.g. `"café" is spoken as "cafe"`; one line each
};

/// Folds À–ž (Latin-1 Supplement and Latin Extended-A letters: é → e, ß → ss, Œ → OE, …) and
/// typographic punctuation (’ “ ” – — … no-break space) to ASCII, drops any other non-ASCII
/// character and warns, per word, what was folded or dropped. Throws UsageError naming the
/// byte offset for text that is not valid UTF-8.
SpeakableText speakable_text(const std::string& text);

/// Longest prompt mofrag takes, in characters (UTF-8 code points): one line of a prompts file,
/// a sentence or a few read aloud as one take. Labelling aligns the whole prompt to its
/// recording at a cost that grows with its length (a 180,000-character prompt: 50 s).
constexpr std::size_t kMaxPromptChars = 2000;

/// Longest piece speech_pieces() makes, in words.
constexpr int kMaxSpeechPieceWords = 60;

/// `text` (ASCII, as from speakable_text) cut into the pieces speak() gives Festival one at a
/// time; concatenated they give `text` back. Festival's cost for one utterance grows faster
/// than its length (one utterance of 1000 words: 11 s, of 2000 words: 40 s, beyond start-up),
/// so a long text is spoken piece by piece and costs time linear in its length: sentences
/// (., ! or ? before white space and a capital, a digit or a quote), sentences of more than
/// kMaxSpeechPieceWords words cut after a comma, semicolon or colon once that many words
/// are reached, and what is still longer cut every kMaxSpeechPieceWords words. A piece
/// without a letter or digit is joined to the piece before it (or after it, at the start).
std::vector<std::string> speech_pieces(const std::string& text);

}  // namespace mofrag::tts
