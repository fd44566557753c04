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

// One decoder for the process: loading the model and the 130k-word dictionary takes about a
// second, and PocketSphinx is not re-entrant.
class Sphinx {
public:
    static Sphinx& instance() {
        static Sphinx* s = new Sphinx;  // never destroyed (used until exit)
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
    void start() {
        const SphinxModel m = sphinx_model();
        err_set_logfp(nullptr);
        cmd_ln_t* config = cmd_ln_init(nullptr, ps_args(), TRUE, "-hmm", m.hmm.c_str(), "-dict", m.dict.c_str(),
                                       "-remove_silence", "no", "-dither", "no", "-bestpath", "no",
                                       "-allphone_ci", "yes", "-logfn", "/dev/null",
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

Decode phone_loop(const std::vector<std::int16_t>& pcm) {
    Sphinx& s = Sphinx::instance();
    std::lock_guard<std::mutex> lock(s.mutex);
    ps_decoder_t* ps = s.decoder();
    if (ps_set_search(ps, "phone_loop") < 0) throw Error("PocketSphinx has no phone loop search");
    return run(ps, pcm);
}

}  // namespace mofrag::align
