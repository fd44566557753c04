#include "align/label.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <fstream>
#include <functional>
#include <mutex>
#include <numeric>
#include <sstream>

#include "align/audio_features.h"
#include "align/dtw.h"
#include "align/phones.h"
#include "align/recognizer.h"
#include "replay/json_file.h"
#include "replay/text_lines.h"
#include "replay/textgrid.h"
#include "replay/wav.h"
#include "tts/festival.h"
#include "tts/text.h"

namespace mofrag::align {

namespace {

constexpr int kDecodeRate = 100;  // PocketSphinx's frames per second
constexpr int kWarpRate = 200;    // frames per second of the warp (5 ms, finer than the decoder's)

std::string lower(std::string s) {
    for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
    return s;
}

bool blank(const std::string& s) {
    return std::all_of(s.begin(), s.end(), [](char c) { return std::isspace(static_cast<unsigned char>(c)); });
}

// Word of a decoded segment without PocketSphinx's alternative-pronunciation suffix "(2)".
std::string base_word(const std::string& w) {
    const auto p = w.find('(');
    return p == std::string::npos ? w : w.substr(0, p);
}

// Cepstral mean and variance normalisation over the utterance, then deltas (±2 frames at the
// warp rate): speaker and channel differences in level cancel, transitions count.
Eigen::MatrixXf warp_features(const Eigen::MatrixXf& c) {
    if (c.rows() == 0) return c;
    Eigen::MatrixXf n = c;
    const Eigen::RowVectorXf mean = n.colwise().mean();
    n.rowwise() -= mean;
    Eigen::RowVectorXf sd = (n.array().square().colwise().sum() / std::max<Eigen::Index>(1, n.rows())).sqrt();
    for (Eigen::Index j = 0; j < sd.size(); ++j) sd(j) = std::max(sd(j), 1e-3f);
    n.array().rowwise() /= sd.array();
    const Eigen::Index R = n.rows(), D = n.cols();
    Eigen::MatrixXf out(R, 2 * D);
    out.leftCols(D) = n;
    const int K = 4;  // 20 ms each side
    for (Eigen::Index i = 0; i < R; ++i) {
        const Eigen::Index a = std::max<Eigen::Index>(0, i - K), b = std::min<Eigen::Index>(R - 1, i + K);
        out.block(i, D, 1, D) = (n.row(b) - n.row(a)) / static_cast<float>(std::max<Eigen::Index>(1, b - a)) * K;
    }
    return out;
}

// Acoustic log-likelihood the phone loop gives to frames [a, b] (decoder frames), apportioning
// each phone's score over its frames.
double free_score(const Decode& free, int a, int b) {
    double sum = 0;
    for (const auto& s : free.segments) {
        const int lo = std::max(a, s.first_frame), hi = std::min(b, s.last_frame);
        if (hi < lo) continue;
        sum += s.acoustic * (hi - lo + 1) / std::max(1, s.last_frame - s.first_frame + 1);
    }
    return sum;
}

struct WordSpan {
    std::string word;
    int first = 0, last = 0;  // decoder frames, inclusive
    double acoustic = 0;
};

// The prompt's words in a forced decode, in order (fillers and silences left out); empty when
// the decode does not hold every word once in order.
std::vector<WordSpan> prompt_words(const Decode& d, const std::vector<std::string>& words) {
    std::vector<WordSpan> out;
    for (const auto& s : d.segments) {
        const std::string w = base_word(s.label);
        if (out.size() < words.size() && w == words[out.size()])
            out.push_back({w, s.first_frame, s.last_frame, s.acoustic});
    }
    if (out.size() != words.size()) out.clear();
    return out;
}

Alignment flagged(Alignment a, const std::string& reason) {
    a.flagged = true;
    a.reason = reason;
    return a;
}

std::string fixed(double v, int digits) {
    std::ostringstream o;
    o.setf(std::ios::fixed);
    o.precision(digits);
    o << v;
    return o.str();
}

std::mutex& label_mutex() {
    static std::mutex m;
    return m;
}

// Festival's phones of word `w` (silences left out).
std::vector<std::string> festival_word_phones(const tts::Utterance& u, const WordSegment& w) {
    std::vector<std::string> out;
    for (const auto& p : u.phones)
        if (p.start_s >= w.start_s - 1e-6 && p.end_s <= w.end_s + 1e-6 && p.label != "pau" && p.label != "h#" &&
            p.label != "brth")
            out.push_back(p.label);
    return out;
}

// A decoded phone of the phone alignment, times in s on the recording's clock.
struct TimedPhone {
    std::string arpabet;
    double start = 0, end = 0;
};

// Which alternative of each word the decoded phone sequence is: the grammar forces the sequence
// to be one alternative per word, in order, but several splits may spell the same phones, so
// search them (a word has few alternatives). Returns the chosen alternative per word, or empty.
std::vector<size_t> parse_alternatives(const std::vector<std::string>& seq, const std::vector<WordPronunciations>& words) {
    const size_t W = words.size(), N = seq.size();
    // reach[k][i]: words [k, W) can spell seq[i, N); 0 unknown, 1 yes, 2 no.
    std::vector<std::vector<char>> memo(W + 1, std::vector<char>(N + 1, 0));
    std::function<bool(size_t, size_t)> ok = [&](size_t k, size_t i) -> bool {
        if (k == W) return i == N;
        char& m = memo[k][i];
        if (m) return m == 1;
        m = 2;
        for (const auto& alt : words[k])
            if (i + alt.size() <= N && std::equal(alt.begin(), alt.end(), seq.begin() + static_cast<long>(i)) &&
                ok(k + 1, i + alt.size())) {
                m = 1;
                break;
            }
        return m == 1;
    };
    if (!ok(0, 0)) return {};
    std::vector<size_t> chosen;
    size_t i = 0;
    for (size_t k = 0; k < W; ++k)
        for (size_t a = 0; a < words[k].size(); ++a) {
            const auto& alt = words[k][a];
            if (i + alt.size() <= N && std::equal(alt.begin(), alt.end(), seq.begin() + static_cast<long>(i)) &&
                ok(k + 1, i + alt.size())) {
                chosen.push_back(a);
                i += alt.size();
                break;
            }
        }
    return chosen;
}

// Spectral change at each 2.5 ms step: distance between the mean normalised MFCCs of the 10 ms
// before and the 10 ms after (c0 included: level changes are boundaries too).
constexpr int kRefineRate = 400;
Eigen::VectorXf spectral_change(const Audio& rec) {
    Eigen::MatrixXf c = mfcc(rec, kRefineRate);
    const Eigen::Index R = c.rows();
    Eigen::VectorXf out = Eigen::VectorXf::Zero(R);
    if (R < 10) return out;
    const Eigen::RowVectorXf mean = c.colwise().mean();
    c.rowwise() -= mean;
    Eigen::RowVectorXf sd = (c.array().square().colwise().sum() / static_cast<float>(R)).sqrt();
    for (Eigen::Index j = 0; j < sd.size(); ++j) sd(j) = std::max(sd(j), 1e-3f);
    c.array().rowwise() /= sd.array();
    constexpr int K = 4;  // 10 ms each side
    // A boundary at step b lies between frames b-1 and b, whose windows are centred 12.8 ms
    // after their starts: frame j's centre is (j + 5.12) steps, so the change between the
    // frames centred just before and after time b·2.5 ms is between rows b-5-K.. and b-5..
    for (Eigen::Index b = 0; b < R; ++b) {
        const Eigen::Index mid = b - 5;
        if (mid - K < 0 || mid + K > R) continue;
        const Eigen::RowVectorXf before = c.middleRows(mid - K, K).colwise().mean();
        const Eigen::RowVectorXf after = c.middleRows(mid, K).colwise().mean();
        out(b) = (after - before).norm();
    }
    return out;
}

// Aligner::Hmm: PocketSphinx forced onto the prompt's phones. Fills a.phones (Festival names,
// tiling [0, duration]) and a.words; false when the decoder finds no path through the grammar.
bool hmm_phones(Alignment& a, const Audio& rec, const std::vector<std::int16_t>& pcm, const tts::Utterance& ref,
                const std::vector<WordPronunciations>& prons, const std::vector<std::vector<std::string>>& festival,
                const LabelOptions& options) {
    const int fr = options.hmm_frame_rate;
    // A segment of frames [f, g] spans [f, g + 1) frames; frame f's window (25.6 ms) starts at
    // f/fr s, so the boundary between frames f-1 and f lies between their centres, 12.8 ms
    // minus half a frame after f/fr. On Festival speech of known timing (310 boundaries, two
    // voices) the decoder's boundaries come out 5 ms later than that on average, and so do
    // they on real speech: the model's delta features smear a transition over a few frames.
    constexpr double kDecoderLag = 0.005;
    const double offset = 0.0128 - 0.5 / fr - kDecoderLag;
    const double end = rec.duration_s();
    // The decoder sees the recording at `shifts` offsets within one frame (silence prepended):
    // each decode's boundaries fall on its own frame grid, and their mean is finer than one.
    const int shifts = options.hmm_shifts;
    const int step = kAlignRate / fr / shifts;
    std::vector<TimedPhone> seq;  // decoded phones; silences and fillers left out
    std::vector<std::string> names;
    int used = 0;
    for (int k = 0; k < shifts; ++k) {
        std::vector<std::int16_t> shifted(static_cast<size_t>(k * step), 0);
        shifted.insert(shifted.end(), pcm.begin(), pcm.end());
        const Decode d = phone_alignment(shifted, prons, fr);
        if (!d.complete) {
            if (k == 0) return false;
            continue;
        }
        const double lead = static_cast<double>(k * step) / kAlignRate;
        auto time = [&](int frame) { return std::clamp(frame / static_cast<double>(fr) + offset - lead, 0.0, end); };
        std::vector<TimedPhone> one;
        for (const auto& s : d.segments)
            if (!s.label.empty() && s.label[0] != '<' && s.label[0] != '[')
                one.push_back({s.label, time(s.first_frame), time(s.last_frame + 1)});
        std::vector<std::string> n;
        for (const auto& p : one) n.push_back(p.arpabet);
        if (k == 0) {
            seq = one;
            names = n;
            used = 1;
            continue;
        }
        if (n != names) continue;  // another path: keep the decodes that agree with the first
        for (size_t i = 0; i < seq.size(); ++i) {
            seq[i].start += one[i].start;
            seq[i].end += one[i].end;
        }
        ++used;
    }
    if (used > 1) {
        for (auto& p : seq) {
            p.start /= used;
            p.end /= used;
        }
    }
    const std::vector<size_t> chosen = parse_alternatives(names, prons);
    if (chosen.size() != prons.size() || seq.empty()) return false;

    // Phones with Festival's names: where the chosen pronunciation is Festival's, its phones
    // one for one (a syllabic "el" spans the two decoded phones AH L); otherwise the ARPAbet
    // phone's radio name. Silence inside a word, and silence between words shorter than
    // kMinPause, belongs to the phone after it (a stop's closure); longer silence between
    // words is a pause.
    constexpr double kMinPause = 0.03;
    std::vector<PhoneSegment> phones;
    std::vector<std::pair<size_t, size_t>> word_phones;  // [first, last] index into phones
    size_t i = 0;
    for (size_t k = 0; k < prons.size(); ++k) {
        const auto& alt = prons[k][chosen[k]];
        std::vector<std::string> labels;
        std::vector<size_t> spans;  // decoded phones per label
        if (arpabet_of(festival[k]) == alt) {
            for (const auto& f : festival[k]) {
                labels.push_back(f);
                spans.push_back(arpabet_of({f}).size());
            }
        } else {
            for (const auto& p : alt) {
                labels.push_back(festival_of(p).value_or("pau"));
                spans.push_back(1);
            }
        }
        double start = seq[i].start;
        if (!phones.empty()) {
            const double prev = phones.back().end_s;
            if (start - prev >= kMinPause) phones.push_back({"pau", prev, start});
            else start = prev;
        }
        const size_t first = phones.size();
        size_t j = i;
        for (size_t l = 0; l < labels.size(); ++l) {
            j += spans[l];
            phones.push_back({labels[l], start, std::max(start, seq[j - 1].end)});
            start = phones.back().end_s;
        }
        word_phones.emplace_back(first, phones.size() - 1);
        i += alt.size();
    }
    // Leading and trailing pauses tile [0, end].
    size_t shift = 0;
    if (phones.front().start_s > 0) {
        phones.insert(phones.begin(), {"pau", 0.0, phones.front().start_s});
        shift = 1;
    }
    phones.front().start_s = 0;
    if (phones.back().end_s < end) phones.push_back({"pau", phones.back().end_s, end});
    phones.back().end_s = end;

    // Refinement: each boundary between two phones moves to the strongest spectral change
    // within the radius, staying 5 ms inside its neighbours.
    if (options.refine_radius_s > 0 && phones.size() > 1) {
        const Eigen::VectorXf change = spectral_change(rec);
        const int radius = static_cast<int>(std::lround(options.refine_radius_s * kRefineRate));
        for (size_t p = 0; p + 1 < phones.size(); ++p) {
            const double b = phones[p].end_s;
            const double lo = phones[p].start_s + 0.005, hi = phones[p + 1].end_s - 0.005;
            const int c = static_cast<int>(std::lround(b * kRefineRate));
            int best = -1;
            float best_score = 0;
            for (int q = c - radius; q <= c + radius; ++q) {
                if (q < 0 || q >= change.size()) continue;
                const double t = static_cast<double>(q) / kRefineRate;
                if (t <= lo || t >= hi) continue;
                if (best < 0 || change(q) > best_score) {
                    best = q;
                    best_score = change(q);
                }
            }
            if (best >= 0) phones[p].end_s = phones[p + 1].start_s = static_cast<double>(best) / kRefineRate;
        }
    }
    a.phones = phones;
    a.words.clear();
    for (size_t k = 0; k < prons.size(); ++k)
        a.words.push_back({ref.words[k].label, phones[word_phones[k].first + shift].start_s,
                           phones[word_phones[k].second + shift].end_s});
    return true;
}

}  // namespace

const char* aligner_name(Aligner a) { return a == Aligner::Hmm ? "hmm" : "synth"; }

std::optional<Aligner> aligner_from_name(const std::string& name) {
    if (name == "hmm") return Aligner::Hmm;
    if (name == "synth") return Aligner::Synthesis;
    return std::nullopt;
}

UnknownWordError::UnknownWordError(const std::string& word)
    : Error("\"" + word + "\" is in neither the CMU dictionary nor Festival's lexicon: give its pronunciation with "
            "--lexicon FILE (a line \"" + word + " PHONES…\", ARPAbet as in the CMU dictionary)"),
      word_(word) {}

Lexicon read_lexicon(const std::filesystem::path& path) {
    Lexicon out;
    for (const auto& line : replay::read_text_lines(path, "lexicon")) {
        const std::string at = "line " + std::to_string(line.number) + ": ";
        std::istringstream words(line.text);
        std::string word;
        if (!(words >> word) || word[0] == '#' || word.rfind(";;", 0) == 0) continue;
        std::vector<std::string> phones;
        std::string p;
        while (words >> p) {
            if (phones.size() == kMaxLexiconPhones)
                throw FormatError(path, line.offset, at + "\"" + word + "\" has more than " +
                                                         std::to_string(kMaxLexiconPhones) + " phones");
            auto f = festival_of(p);
            if (!f || *f == "pau" || *f == "h#" || *f == "brth")
                throw FormatError(path, line.offset, at + "\"" + p + "\" is neither an ARPAbet nor a Festival phone");
            phones.push_back(*f);
        }
        if (phones.empty()) throw FormatError(path, line.offset, at + "\"" + word + "\" has no phones");
        // The word as Festival will be given it, checked here so that the error names the line.
        tts::SpeakOptions check;
        check.pronunciations[lower(word)] = phones;
        std::string why;
        if (!check.valid(&why)) throw FormatError(path, line.offset, at + why);
        out[lower(word)] = phones;
    }
    return out;
}

bool LabelOptions::valid(std::string* why) const {
    tts::SpeakOptions o;
    o.voice = voice;
    o.pronunciations = lexicon;
    if (!o.valid(why)) return false;
    if (!(word_slack_s >= 0.01 && word_slack_s <= 1.0)) {
        if (why) *why = "word_slack_s must be in [0.01, 1] s, got " + std::to_string(word_slack_s);
        return false;
    }
    if (!(min_speech_coverage >= 0 && min_speech_coverage <= 1)) {
        if (why) *why = "min_speech_coverage must be in [0, 1], got " + std::to_string(min_speech_coverage);
        return false;
    }
    if (!(refine_radius_s >= 0 && refine_radius_s <= 0.05)) {
        if (why) *why = "refine_radius_s must be in [0, 0.05] s, got " + std::to_string(refine_radius_s);
        return false;
    }
    if (!(same_voice_dtw_cost >= 0)) {
        if (why) *why = "same_voice_dtw_cost must be ≥ 0, got " + std::to_string(same_voice_dtw_cost);
        return false;
    }
    if (hmm_shifts < 1 || hmm_shifts > 4) {
        if (why) *why = "hmm_shifts must be 1 to 4, got " + std::to_string(hmm_shifts);
        return false;
    }
    if (hmm_frame_rate != 100 && hmm_frame_rate != 200) {
        if (why) *why = "hmm_frame_rate must be 100 or 200, got " + std::to_string(hmm_frame_rate);
        return false;
    }
    if (!std::isfinite(min_word_score) || !std::isfinite(min_score)) {
        if (why) *why = "the score thresholds must be finite";
        return false;
    }
    return true;
}

Alignment label(const Audio& audio, const std::string& text, const LabelOptions& options) {
    std::string why;
    if (!options.valid(&why)) throw UsageError(why);
    if (blank(text)) throw UsageError("no prompt text to align the recording to (--text)");
    if (replay::utf8_length(text) > tts::kMaxPromptChars)
        throw UsageError("the prompt is " + std::to_string(replay::utf8_length(text)) + " characters; a prompt to label is at most " +
                         std::to_string(tts::kMaxPromptChars) + " (a few sentences read as one take)");
    std::lock_guard<std::mutex> lock(label_mutex());

    Alignment a;
    a.text = text;
    a.voice = options.voice;
    a.aligner = aligner_name(options.aligner);
    a.duration_s = audio.duration_s();

    // 1. The reference rendering, and the words with their pronunciations.
    tts::SpeakOptions so;
    so.voice = options.voice;
    so.pronunciations = options.lexicon;
    const tts::Utterance ref = tts::speak(text, so);
    a.warnings = ref.warnings;
    std::vector<std::string> words;
    std::vector<std::pair<std::string, std::vector<std::string>>> extra;
    for (const auto& w : ref.words) {
        std::string word = lower(w.label);
        words.push_back(word);
        if (auto it = options.lexicon.find(word); it != options.lexicon.end()) {
            extra.emplace_back(word, arpabet_of(it->second));
            continue;
        }
        if (cmu_pronunciation(word)) continue;
        if (!tts::in_lexicon(word, options.voice)) throw UnknownWordError(word);
        // Festival knows it, the CMU dictionary does not: PocketSphinx gets what Festival said.
        std::vector<std::string> said;
        for (const auto& p : ref.phones)
            if (p.start_s >= w.start_s - 1e-6 && p.end_s <= w.end_s + 1e-6) said.push_back(p.label);
        extra.emplace_back(word, arpabet_of(said));
        a.warnings.push_back("\"" + word + "\" is not in the CMU dictionary: aligned with Festival's pronunciation");
    }
    for (auto& [word, phones] : extra)
        if (phones.empty()) throw UnknownWordError(word);

    // 2. The recording.
    if (audio.samples.empty() || a.duration_s <= 0) return flagged(a, "the recording is empty");
    const Audio rec = mono_16k(audio);
    const Eigen::VectorXf energy = frame_energy_db(rec, kWarpRate);
    const float loudest = energy.size() ? energy.maxCoeff() : -120.f;
    if (loudest < -55.f)
        return flagged(a, "the recording is silent (loudest 25 ms at " + fixed(loudest, 0) + " dBFS)");

    // 3. PocketSphinx: the prompt forced on the recording, and a free phone loop.
    const std::vector<std::int16_t> pcm = pcm16(rec);
    const Decode forced = forced_alignment(pcm, words, extra);
    const Decode free = phone_loop(pcm);
    const std::vector<WordSpan> spans = prompt_words(forced, words);

    // 4. Scores: per word, the forced alignment's acoustic log-likelihood against the free
    // decode's over the same frames. A recording of the prompt scores near 0 (the phone loop
    // is free to pick any phones, so it is never much worse); a word that was not said scores
    // well below.
    // Short words (a few frames) score noisily on their own, so each word is scored together
    // with its neighbours until the window holds kScoreWindow frames.
    constexpr int kScoreWindow = 30;
    std::vector<double> llr_sum(spans.size());
    std::vector<int> nframes(spans.size());
    double sum = 0;
    int frames = 0;
    for (size_t i = 0; i < spans.size(); ++i) {
        nframes[i] = spans[i].last - spans[i].first + 1;
        llr_sum[i] = spans[i].acoustic - free_score(free, spans[i].first, spans[i].last);
        sum += llr_sum[i];
        frames += nframes[i];
    }
    a.worst_word_score = 0;
    for (size_t i = 0; i < spans.size(); ++i) {
        size_t lo = i, hi = i;
        double s = llr_sum[i];
        int n = nframes[i];
        while (n < kScoreWindow && (lo > 0 || hi + 1 < spans.size())) {
            const bool left = lo > 0 && (hi + 1 >= spans.size() || nframes[lo - 1] <= nframes[hi + 1]);
            const size_t k = left ? --lo : ++hi;
            s += llr_sum[k];
            n += nframes[k];
        }
        const double llr = s / std::max(1, n);
        if (a.worst_word.empty() || llr < a.worst_word_score) {
            a.worst_word_score = llr;
            a.worst_word = spans[i].word;
        }
    }
    a.score = frames > 0 ? sum / frames : 0;

    // Speech the words do not cover: frames within 30 dB of the loudest outside every word.
    int speech = 0, covered = 0;
    for (Eigen::Index f = 0; f < energy.size(); ++f) {
        if (energy(f) < loudest - 30.f) continue;
        ++speech;
        const double t = (static_cast<double>(f) + 0.5) / kWarpRate;
        for (const auto& s : spans)
            if (t >= static_cast<double>(s.first) / kDecodeRate - 0.02 && t <= static_cast<double>(s.last + 1) / kDecodeRate + 0.02) {
                ++covered;
                break;
            }
    }
    a.speech_coverage = speech > 0 ? static_cast<double>(covered) / speech : 0;

    const bool anchored = spans.size() == ref.words.size() && !spans.empty();
    Alignment hmm = a;
    bool hmm_ok = false;
    if (options.aligner == Aligner::Hmm) {
        // Each word: Festival's pronunciation, then the CMU dictionary's variants (or the
        // lexicon option's pronunciation alone).
        std::vector<WordPronunciations> prons;
        std::vector<std::vector<std::string>> festival;
        for (size_t k = 0; k < ref.words.size(); ++k) {
            festival.push_back(festival_word_phones(ref, ref.words[k]));
            WordPronunciations alts;
            auto add = [&](const std::vector<std::string>& p) {
                if (!p.empty() && std::find(alts.begin(), alts.end(), p) == alts.end()) alts.push_back(p);
            };
            if (auto it = options.lexicon.find(words[k]); it != options.lexicon.end()) {
                add(arpabet_of(it->second));
            } else {
                add(arpabet_of(festival.back()));
                for (const auto& v : cmu_pronunciations(words[k])) add(v);
            }
            if (alts.empty()) throw UnknownWordError(words[k]);
            prons.push_back(alts);
        }
        hmm_ok = hmm_phones(hmm, rec, pcm, ref, prons, festival, options);
        if (!hmm_ok) a.warnings.push_back("PocketSphinx finds no path through the prompt's phones: aligned by synthesis");
    }

    // 5. The warp: reference frames within word i may only meet recording frames within the
    // slack of PocketSphinx's span of word i; pauses between words likewise between the spans.
    // Also the second opinion of Aligner::Hmm: how close the recording is to the rendering.
    // Returns why the warp failed, empty when a.phones and a.words hold its labels.
    const auto synthesis = [&]() -> std::string {
        const Audio ref16 = mono_16k(ref.audio);
        const Eigen::MatrixXf F = warp_features(mfcc(ref16, kWarpRate));
        const Eigen::MatrixXf G = warp_features(mfcc(rec, kWarpRate));
        const int R = static_cast<int>(F.rows()), Q = static_cast<int>(G.rows());
        if (R == 0 || Q == 0) return "the recording is too short to align";
        const int slack = static_cast<int>(std::lround(options.word_slack_s * kWarpRate));
        std::vector<BandRow> band(static_cast<size_t>(R), BandRow{0, Q - 1});
        if (anchored) {
            auto rec_frame = [&](int decoder_frame) { return decoder_frame * kWarpRate / kDecodeRate; };
            for (int j = 0; j < R; ++j) {
                const double t = (static_cast<double>(j) + 0.5) / kWarpRate;
                int lo = 0, hi = Q - 1;
                size_t i = 0;
                while (i < ref.words.size() && ref.words[i].end_s <= t) ++i;
                if (i < ref.words.size() && ref.words[i].start_s <= t) {  // inside word i
                    lo = rec_frame(spans[i].first) - slack;
                    hi = rec_frame(spans[i].last + 1) + slack;
                } else {  // the pause before word i (i == size: after the last word)
                    lo = i == 0 ? 0 : rec_frame(spans[i - 1].last + 1) - slack;
                    hi = i == spans.size() ? Q - 1 : rec_frame(spans[i].first) + slack;
                }
                band[static_cast<size_t>(j)] = {std::max(0, lo), std::min(Q - 1, hi)};
            }
        }
        // Without word spans (or when they leave no path) the warp keeps to a wide band around the
        // diagonal: the full R × Q table of a minute-long take would need gigabytes.
        auto diagonal_band = [&] {
            const int half = std::max(kWarpRate, Q / 4);
            std::vector<BandRow> b(static_cast<size_t>(R));
            for (int j = 0; j < R; ++j) {
                const int c = static_cast<int>(static_cast<long>(j) * (Q - 1) / std::max(1, R - 1));
                b[static_cast<size_t>(j)] = {std::max(0, c - half), std::min(Q - 1, c + half)};
            }
            return b;
        };
        if (!anchored) band = diagonal_band();
        WarpPath path = dtw_path(F, G, band);
        if (!path.ok && anchored) path = dtw_path(F, G, diagonal_band());
        if (!path.ok) return "the recording cannot be warped onto the prompt's rendering";
        a.dtw_cost = path.cost_per_step;

        // 6. Festival's boundaries through the warp.
        const double rec_end = rec.duration_s();
        auto map_time = [&](double t) {
            const double x = std::clamp(t * kWarpRate, 0.0, static_cast<double>(R - 1));
            const auto j = static_cast<size_t>(std::floor(x));
            const size_t k = std::min(j + 1, static_cast<size_t>(R - 1));
            const double frac = x - static_cast<double>(j);
            const double q = path.rec_of_ref[j] * (1 - frac) + path.rec_of_ref[k] * frac;
            return std::clamp(q / kWarpRate, 0.0, rec_end);
        };
        std::vector<double> ends;
        for (size_t i = 0; i + 1 < ref.phones.size(); ++i) ends.push_back(map_time(ref.phones[i].end_s));
        constexpr double kMinPhone = 1.0 / kWarpRate;
        double t = 0;
        for (size_t i = 0; i < ref.phones.size(); ++i) {
            const double room = rec_end - kMinPhone * static_cast<double>(ref.phones.size() - 1 - i);
            const double end = i + 1 == ref.phones.size() ? rec_end : std::clamp(ends[i], t + kMinPhone, std::max(t + kMinPhone, room));
            a.phones.push_back({ref.phones[i].label, t, std::min(end, rec_end)});
            t = a.phones.back().end_s;
        }
        for (const auto& w : ref.words) {
            // A word starts where its first phone starts and ends where its last phone ends.
            double start = map_time(w.start_s), end = map_time(w.end_s);
            for (size_t i = 0; i < ref.phones.size(); ++i) {
                if (std::abs(ref.phones[i].start_s - w.start_s) < 1e-6) start = a.phones[i].start_s;
                if (std::abs(ref.phones[i].end_s - w.end_s) < 1e-6) end = a.phones[i].end_s;
            }
            a.words.push_back({w.label, start, std::max(start, end)});
        }
        return "";
    };
    const std::string warp_failed = synthesis();
    // Aligner::Hmm's phones, unless the recording is Festival's own voice (the warp then
    // follows it far more closely than the acoustic model does: 96-98% of boundaries within
    // 20 ms against 81-91%).
    if (hmm_ok && (!warp_failed.empty() || a.dtw_cost >= options.same_voice_dtw_cost)) {
        a.phones = hmm.phones;
        a.words = hmm.words;
        a.aligner = aligner_name(Aligner::Hmm);
    } else {
        if (!warp_failed.empty()) return flagged(a, warp_failed);
        a.aligner = aligner_name(Aligner::Synthesis);
    }

    // 7. Flagging, the clearest reason first.
    if (!anchored) {
        return flagged(a, "the recording does not match the prompt: PocketSphinx finds no path through its words");
    }
    if (a.worst_word_score < options.min_word_score)
        return flagged(a, "the recording does not match the prompt: \"" + a.worst_word + "\" scores " +
                              fixed(a.worst_word_score, 2) + " per frame (below " + fixed(options.min_word_score, 2) + ")");
    if (a.score < options.min_score)
        return flagged(a, "the recording does not match the prompt: it scores " + fixed(a.score, 2) +
                              " per frame (below " + fixed(options.min_score, 2) + ")");
    if (a.speech_coverage < options.min_speech_coverage)
        return flagged(a, "the recording has speech the prompt does not account for: only " +
                              fixed(100 * a.speech_coverage, 0) + "% of it lies in the prompt's words");
    return a;
}

nlohmann::json label_json(const Alignment& a) {
    auto segs = [](const std::vector<Segment>& v) {
        nlohmann::json out = nlohmann::json::array();
        for (const auto& s : v) out.push_back({{"label", s.label}, {"start_s", s.start_s}, {"end_s", s.end_s}});
        return out;
    };
    return {{"text", a.text},
            {"voice", a.voice},
            {"aligner", a.aligner},
            {"duration_s", a.duration_s},
            {"score", a.score},
            {"worst_word_score", a.worst_word_score},
            {"worst_word", a.worst_word},
            {"speech_coverage", a.speech_coverage},
            {"dtw_cost", a.dtw_cost},
            {"flagged", a.flagged},
            {"reason", a.reason},
            {"warnings", a.warnings},
            {"words", segs(a.words)},
            {"phones", segs(a.phones)}};
}

LabelFiles label_files(const std::filesystem::path& take) {
    std::filesystem::path stem = take;
    stem.replace_extension();
    return {std::filesystem::path(stem.string() + ".TextGrid"), std::filesystem::path(stem.string() + ".label.json")};
}

void write_label(const LabelFiles& files, const Alignment& a) {
    if (!a.phones.empty())
        replay::write_textgrid(files.textgrid, replay::textgrid_from_segments(a.phones, a.words, a.duration_s));
    std::ofstream out(files.json, std::ios::binary | std::ios::trunc);
    if (!out) throw IoError(files.json, "cannot write the label file");
    out << label_json(a).dump(2) << '\n';
    out.flush();
    if (!out) throw IoError(files.json, "write error (disk full?)");
}

Alignment label_take(const std::filesystem::path& wav, const std::string& text, const LabelOptions& options) {
    Alignment a = label(replay::read_wav(wav), text, options);
    write_label(label_files(wav), a);
    return a;
}

}  // namespace mofrag::align
