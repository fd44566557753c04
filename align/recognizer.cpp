#include "align/recognizer.h"

#include <pocketsphinx.h>
#include <sphinxbase/err.h>

#include <cctype>
#include <filesystem>
#include <map>
#include <mutex>
#include <sstream>

#include "core/error.h"

namespace mofrag::align {

namespace {

std::string upper(std::string s) {
    for (char& c : s) c = static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
    return s;
}

// One decoder per frame rate for the process: loading the model and the 130k-word dictionary
// takes about a second, and PocketSphinx is not re-entrant. The 10 ms decoder serves the word
// alignment, the phone loop and (by default) the phone alignment; a 5 ms one only when asked.
class Sphinx {
public:
    static Sphinx& instance(int frame_rate = 100) {
        static std::mutex m;
        // Never destroyed (used until exit); the table itself outlives static destruction, so
        // the decoders stay reachable to the end.
        static auto* all = new std::map<int, Sphinx*>;
        std::lock_guard<std::mutex> lock(m);
        Sphinx*& s = (*all)[frame_rate];
        if (!s) s = new Sphinx(frame_rate);
        return *s;
    }
    std::mutex mutex;

    ps_decoder_t* decoder() {
        if (!ps_) start();
        return ps_;
    }
    void add_words(const std::vector<std::pair<std::string, std::vector<std::string>>>& extra) {
        for (const auto& [w, phones] : extra) {
            std::string joined;
            for (const auto& p : phones) joined += (joined.empty() ? "" : " ") + upper(p);
            auto it = added_.find(w);
            if (it != added_.end() && it->second == joined) continue;
            if (ps_add_word(decoder(), w.c_str(), joined.c_str(), TRUE) < 0)
                throw Error("PocketSphinx cannot add the word \"" + w + "\" (" + joined + ")");
            added_[w] = joined;
        }
    }

private:
    explicit Sphinx(int frame_rate) : frame_rate_(frame_rate) {}
    void start() {
        const SphinxModel m = sphinx_model();
        err_set_logfp(nullptr);
        const std::string frate = std::to_string(frame_rate_);
        cmd_ln_t* config = cmd_ln_init(nullptr, ps_args(), TRUE, "-hmm", m.hmm.c_str(), "-dict", m.dict.c_str(),
                                       "-remove_silence", "no", "-dither", "no", "-bestpath", "no",
                                       "-allphone_ci", "yes", "-logfn", "/dev/null", "-frate", frate.c_str(),
                                       nullptr);
        if (!config) throw Error("PocketSphinx rejects its configuration");
        ps_ = ps_init(config);
        cmd_ln_free_r(config);
        if (!ps_) throw Error("PocketSphinx cannot load the model " + m.hmm);
        // The phone loop: context-independent phones (-allphone_ci; with triphones it decodes
        // at several times real time), no phone language model, so every phone may follow
        // every other and it scores the acoustics alone.
        if (ps_set_allphone(ps_, "phone_loop", nullptr) < 0) throw Error("PocketSphinx cannot set up its phone loop");
    }
    int frame_rate_ = 100;
    ps_decoder_t* ps_ = nullptr;
    std::map<std::string, std::string> added_;
};

Decode run(ps_decoder_t* ps, const std::vector<std::int16_t>& pcm) {
    Decode d;
    if (ps_start_utt(ps) < 0) throw Error("PocketSphinx cannot start an utterance");
    if (!pcm.empty()) ps_process_raw(ps, pcm.data(), pcm.size(), FALSE, TRUE);
    ps_end_utt(ps);
    d.frames = ps_get_n_frames(ps);
    int32 score = 0;
    const char* hyp = ps_get_hyp(ps, &score);
    d.complete = hyp != nullptr;
    logmath_t* lm = ps_get_logmath(ps);
    for (ps_seg_t* seg = ps_seg_iter(ps); seg; seg = ps_seg_next(seg)) {
        DecodedSegment s;
        s.label = ps_seg_word(seg);
        ps_seg_frames(seg, &s.first_frame, &s.last_frame);
        int32 ascr = 0, lscr = 0, lback = 0;
        ps_seg_prob(seg, &ascr, &lscr, &lback);
        // Segment acoustic scores come scaled down by 2^10 (PocketSphinx's senone score shift).
        s.acoustic = logmath_log_to_ln(lm, ascr) * 1024.0;
        d.segments.push_back(s);
    }
    return d;
}

}  // namespace

SphinxModel sphinx_model() {
    const std::filesystem::path root = MOFRAG_SPHINX_MODELDIR "/en-us";
    SphinxModel m{(root / "en-us").string(), (root / "cmudict-en-us.dict").string(),
                  (root / "en-us-phone.lm.bin").string()};
    for (const auto& p : {m.hmm, m.dict, m.phone_lm})
        if (!std::filesystem::exists(p))
            throw Error(p + ": PocketSphinx's US English model is missing (install the Debian package pocketsphinx-en-us)");
    return m;
}

std::optional<std::vector<std::string>> cmu_pronunciation(const std::string& word) {
    Sphinx& s = Sphinx::instance();
    std::lock_guard<std::mutex> lock(s.mutex);
    char* p = ps_lookup_word(s.decoder(), word.c_str());
    if (!p) return std::nullopt;
    std::istringstream in(p);
    std::vector<std::string> out;
    std::string ph;
    while (in >> ph) out.push_back(ph);
    ckd_free(p);
    return out;
}

Decode forced_alignment(const std::vector<std::int16_t>& pcm, const std::vector<std::string>& words,
                        const std::vector<std::pair<std::string, std::vector<std::string>>>& extra) {
    Sphinx& s = Sphinx::instance();
    std::lock_guard<std::mutex> lock(s.mutex);
    ps_decoder_t* ps = s.decoder();
    s.add_words(extra);
    std::string grammar = "#JSGF V1.0;\ngrammar prompt;\npublic <prompt> =";
    for (const auto& w : words) grammar += " " + w;
    grammar += ";\n";
    if (ps_set_jsgf_string(ps, "prompt", grammar.c_str()) < 0 || ps_set_search(ps, "prompt") < 0)
        throw Error("PocketSphinx rejects the prompt grammar");
    return run(ps, pcm);
}

std::vector<std::vector<std::string>> cmu_pronunciations(const std::string& word) {
    std::vector<std::vector<std::string>> out;
    for (int k = 1;; ++k) {
        auto p = cmu_pronunciation(k == 1 ? word : word + "(" + std::to_string(k) + ")");
        if (!p) break;
        out.push_back(*p);
    }
    return out;
}

Decode phone_alignment(const std::vector<std::int16_t>& pcm, const std::vector<WordPronunciations>& words,
                       int frame_rate) {
    if (frame_rate != 100 && frame_rate != 200) throw Error("phone alignment runs at 100 or 200 frames per second");
    Sphinx& s = Sphinx::instance(frame_rate);
    std::lock_guard<std::mutex> lock(s.mutex);
    ps_decoder_t* ps = s.decoder();
    // Each phone is a dictionary word "ph_<phone>" of one phone.
    std::vector<std::pair<std::string, std::vector<std::string>>> tokens;
    std::string grammar = "#JSGF V1.0;\ngrammar phones;\npublic <phones> =";
    for (const auto& alternatives : words) {
        if (alternatives.empty()) throw Error("a word of the prompt has no pronunciation");
        grammar += " (";
        for (size_t a = 0; a < alternatives.size(); ++a) {
            if (alternatives[a].empty()) throw Error("a word of the prompt has an empty pronunciation");
            grammar += a ? " |" : "";
            for (const auto& p : alternatives[a]) {
                std::string token = "ph_";
                for (char c : p) token += static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
                tokens.emplace_back(token, std::vector<std::string>{p});
                grammar += " " + token;
            }
        }
        grammar += " )";
    }
    grammar += ";\n";
    s.add_words(tokens);
    if (ps_set_jsgf_string(ps, "phones", grammar.c_str()) < 0 || ps_set_search(ps, "phones") < 0)
        throw Error("PocketSphinx rejects the phone grammar");
    Decode d = run(ps, pcm);
    for (auto& seg : d.segments)
        if (seg.label.rfind("ph_", 0) == 0) seg.label = upper(seg.label.substr(3));
    return d;
}

Decode phone_loop(const std::vector<std::int16_t>& pcm) {
    Sphinx& s = Sphinx::instance();
    std::lock_guard<std::mutex> lock(s.mutex);
    ps_decoder_t* ps = s.decoder();
    if (ps_set_search(ps, "phone_loop") < 0) throw Error("PocketSphinx has no phone loop search");
    return run(ps, pcm);
}

}  // namespace mofrag::align
