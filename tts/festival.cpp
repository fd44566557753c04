#include "tts/festival.h"

#include <festival.h>
#include <EST_wave_aux.h>
#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <condition_variable>
#include <cstdio>
#include <exception>
#include <functional>
#include <iostream>
#include <locale>
#include <map>
#include <mutex>
#include <sstream>
#include <thread>

#include "core/error.h"
#include "tts/text.h"

// SIOD's stack bookkeeping (libestools, slib.cc; not in the installed headers). The garbage
// collector scans the C stack conservatively from stack_start_ptr to the current frame, and
// the evaluator reports "stack overflow" below stack_limit_ptr; SIOD's own REPL sets both at
// its outermost frame, and so does the Festival thread below.
extern LISP* stack_start_ptr;
extern char* stack_limit_ptr;
extern long stack_size;

#if defined(__SANITIZE_ADDRESS__)
#define MOFRAG_TTS_ASAN 1
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
#define MOFRAG_TTS_ASAN 1
#endif
#endif
#ifdef MOFRAG_TTS_ASAN
// Festival allocates its lexicon and voice features once at start-up and keeps them through
// pointers LeakSanitizer cannot follow (inside the Scheme heap); the amount does not grow
// with use. Every program that links this library speaks through it, so the suppression
// lives here.
extern "C" const char* __lsan_default_suppressions() {
    // SphinxBase's JSGF parser (used by align/ through PocketSphinx) keeps part of each
    // grammar it parses after jsgf_grammar_free; the binaries that label speech link this file.
    return "leak:libestbase.so\nleak:libestools.so\nleak:libsphinxbase.so\n";
}
#endif

namespace mofrag::tts {

namespace {

// SIOD (Festival's Scheme) records an address on the initialising thread's stack and scans
// from there on every garbage collection, and checks recursion depth against a limit derived
// from it. Calling Festival from any other thread would scan the wrong memory, so every call
// runs on one dedicated thread that lives as long as the process, and that thread anchors
// the scan at its outermost frame before each call (live cells held by frames above the
// point where festival_initialize happened to record it would otherwise be collected).
class FestivalThread {
public:
    FestivalThread() : thread_([this] { loop(); }) { thread_.detach(); }

    /// Runs `job` on the Festival thread and waits for it; rethrows what it threw.
    void run(const std::function<void()>& job) {
        std::lock_guard<std::mutex> caller(callers_);
        std::exception_ptr error;
        {
            std::unique_lock<std::mutex> lock(m_);
            job_ = &job;
            error_ = nullptr;
            done_ = false;
            cv_.notify_all();
            cv_.wait(lock, [this] { return done_; });
            error = error_;
        }
        if (error) std::rethrow_exception(error);
    }

private:
    void loop() {
        // The real frame of this outermost function (a local's address could be on a
        // sanitizer's fake stack); every Festival call happens in frames below it.
        char* const anchor = static_cast<char*>(__builtin_frame_address(0));
        for (;;) {
            std::unique_lock<std::mutex> lock(m_);
            cv_.wait(lock, [this] { return job_ != nullptr; });
            const std::function<void()>* job = job_;
            lock.unlock();
            std::exception_ptr error;
            try {
                stack_start_ptr = reinterpret_cast<LISP*>(anchor);
                stack_limit_ptr = anchor - stack_size;
                (*job)();
            } catch (...) {
                error = std::current_exception();
            }
            lock.lock();
            job_ = nullptr;
            error_ = error;
            done_ = true;
            cv_.notify_all();
        }
    }

    std::mutex callers_;  // one caller at a time: Festival is not re-entrant
    std::mutex m_;
    std::condition_variable cv_;
    const std::function<void()>* job_ = nullptr;
    std::exception_ptr error_;
    bool done_ = false;
    std::thread thread_;
};

FestivalThread& festival_thread() {
    // Never destroyed: the thread may still be parked in wait() at exit.
    static FestivalThread* t = new FestivalThread;
    return *t;
}

// Festival writes warnings to stdout (its `cwarn` is cout) and errors to stderr, which would
// corrupt `--json` output. While Festival runs, both descriptors go to a temporary file whose
// contents become the log (and the detail of an error).
class ConsoleCapture {
public:
    ConsoleCapture() {
        std::cout.flush();
        std::cerr.flush();
        std::fflush(stdout);
        std::fflush(stderr);
        file_ = std::tmpfile();
        if (!file_) return;
        saved_out_ = dup(STDOUT_FILENO);
        saved_err_ = dup(STDERR_FILENO);
        if (saved_out_ < 0 || saved_err_ < 0) return;
        dup2(fileno(file_), STDOUT_FILENO);
        dup2(fileno(file_), STDERR_FILENO);
        active_ = true;
    }
    ~ConsoleCapture() { stop(); if (file_) std::fclose(file_); }

    /// Restores the console and returns what was printed meanwhile.
    std::string stop() {
        if (active_) {
            std::cout.flush();
            std::cerr.flush();
            std::fflush(stdout);
            std::fflush(stderr);
            dup2(saved_out_, STDOUT_FILENO);
            dup2(saved_err_, STDERR_FILENO);
            active_ = false;
            std::rewind(file_);
            char buf[4096];
            size_t n;
            while ((n = std::fread(buf, 1, sizeof buf, file_)) > 0) text_.append(buf, n);
        }
        if (saved_out_ >= 0) close(saved_out_);
        if (saved_err_ >= 0) close(saved_err_);
        saved_out_ = saved_err_ = -1;
        return text_;
    }

private:
    FILE* file_ = nullptr;
    int saved_out_ = -1, saved_err_ = -1;
    bool active_ = false;
    std::string text_;
};

std::string trimmed(std::string s) {
    while (!s.empty() && std::isspace(static_cast<unsigned char>(s.back()))) s.pop_back();
    size_t b = 0;
    while (b < s.size() && std::isspace(static_cast<unsigned char>(s[b]))) ++b;
    return s.substr(b);
}

// Last non-empty line of Festival's output, for error messages.
std::string last_line(const std::string& log) {
    std::istringstream in(log);
    std::string line, last;
    while (std::getline(in, line))
        if (!trimmed(line).empty()) last = trimmed(line);
    return last;
}

std::string scheme_string(const std::string& s) {
    std::string out = "\"";
    for (char c : s) {
        if (c == '"' || c == '\\') out += '\\';
        // Control characters confuse Festival's tokenizer; a space separates words the same way.
        out += (static_cast<unsigned char>(c) < 0x20) ? ' ' : c;
    }
    return out + "\"";
}

// State owned by the Festival thread.
struct Festival {
    bool initialised = false;
    std::string init_error;  // non-empty: initialisation failed, and stays failed
    std::vector<std::string> phones;
    std::string silence = "pau";
    std::string voice = "kal_diphone";           // the voice loaded now
    bool hts = false;                            // its waveform synthesis is HTS
    std::map<std::string, std::string> failed;   // voices that did not load, and why
};

Festival& festival() {
    static Festival f;
    return f;
}

std::vector<std::string> lisp_strings(LISP list) {
    std::vector<std::string> out;
    for (LISP p = list; p != NIL; p = cdr(p)) out.emplace_back(get_c_string(car(p)));
    return out;
}

// Runs on the Festival thread.
void ensure_initialised() {
    Festival& f = festival();
    if (f.initialised) {
        if (!f.init_error.empty()) throw Error(f.init_error);
        return;
    }
    f.initialised = true;
    ConsoleCapture capture;
    // Heap in Scheme cells (~24 bytes each): ~12 MB, enough for the voice, the lexicon
    // index and long utterances between garbage collections.
    constexpr int heap_cells = 500000;
    // festival_initialize points SIOD's stack anchor at a local of its own; once it returns
    // that frame is gone and later frames above it would go unscanned, so put back the
    // Festival thread's anchor.
    LISP* const start = stack_start_ptr;
    char* const limit = stack_limit_ptr;
    festival_initialize(/*load_init_files=*/1, heap_cells);
    stack_start_ptr = start;
    stack_limit_ptr = limit;
    if (!festival_eval_command("(voice_kal_diphone)")) {
        const std::string why = last_line(capture.stop());
        f.init_error =
            "Festival cannot load the voice kal_diphone (install the Debian package "
            "festvox-kallpc16k)" + (why.empty() ? std::string() : ": " + why);
        throw Error(f.init_error);
    }
    if (festival_eval_command(
            "(set! mofrag_phones (mapcar car (cadr (assoc 'phones (PhoneSet.description '(phones))))))"))
        f.phones = lisp_strings(siod_get_lval("mofrag_phones", nullptr));
    if (festival_eval_command(
            "(set! mofrag_silence (car (cadr (car (PhoneSet.description '(silences))))))")) {
        LISP s = siod_get_lval("mofrag_silence", nullptr);
        if (s != NIL) f.silence = get_c_string(s);
    }
    festival_eval_command("(set! mofrag_phones nil)");
    if (f.phones.empty()) {
        f.init_error = "Festival loaded kal_diphone but reports no phone set: " + last_line(capture.stop());
        throw Error(f.init_error);
    }
}

// Makes `name` the current voice (runs on the Festival thread, after ensure_initialised).
// Loading a voice costs up to a second, so it happens only when the voice changes.
void select_voice(const std::string& name) {
    Festival& f = festival();
    if (f.voice == name) return;
    if (auto it = f.failed.find(name); it != f.failed.end()) throw Error(it->second);
    ConsoleCapture capture;
    if (!festival_eval_command(("(voice_" + name + ")").c_str())) {
        const std::string why = last_line(capture.stop());
        // Festival may have reset part of the old voice before failing: load it again.
        festival_eval_command(("(voice_" + f.voice + ")").c_str());
        std::string msg = "Festival cannot load the voice " + name +
                          " (is its Debian package installed? e.g. festvox-kallpc16k, festvox-us-slt-hts)" +
                          (why.empty() ? std::string() : ": " + why);
        f.failed[name] = msg;
        throw Error(msg);
    }
    f.voice = name;
    f.hts = festival_eval_command("(set! mofrag_hts (eq? 'HTS (Parameter.get 'Synth_Method)))") &&
            siod_get_lval("mofrag_hts", nullptr) != NIL;
    if (f.hts) festival_eval_command("(set! mofrag_hts_params hts_engine_params)");
    capture.stop();
}

// The modules of Festival's `Text` utterance type up to (not including) waveform synthesis.
constexpr const char* kFrontEnd =
    "(begin (Initialize mofrag_utt) (Text mofrag_utt) (Token_POS mofrag_utt) (Token mofrag_utt)"
    " (POS mofrag_utt) (Phrasify mofrag_utt) (Word mofrag_utt) (Pauses mofrag_utt)"
    " (Intonation mofrag_utt) (PostLex mofrag_utt) (Duration mofrag_utt)"
    " (Int_Targets mofrag_utt) t)";

Utterance speak_on_thread(const std::string& text, const SpeakOptions& options) {
    ensure_initialised();
    const Festival& f = festival();
    Utterance u;
    u.text = text;
    ConsoleCapture capture;
    auto fail = [&](const std::string& what) -> Error {
        festival_eval_command("(set! mofrag_utt nil)");
        const std::string why = last_line(capture.stop());
        return Error("Festival cannot speak \"" + text + "\": " + what + (why.empty() ? "" : " (" + why + ")"));
    };

    std::ostringstream stretch;
    stretch.imbue(std::locale::classic());
    stretch << "(Parameter.set 'Duration_Stretch " << options.duration_stretch << ")";
    // HTS voices take their durations from the HTS engine, which ignores Duration_Stretch:
    // its speed rate (-r, > 1 faster) does the same and updates the segment times.
    if (f.hts)
        stretch << " (set! hts_engine_params (append mofrag_hts_params '((\"-r\" "
                << 1.0 / options.duration_stretch << "))))";
    for (const auto& [word, phones] : options.pronunciations) {
        stretch << " (lex.add.entry '(" << scheme_string(word) << " nil (((";
        for (size_t i = 0; i < phones.size(); ++i) stretch << (i ? " " : "") << phones[i];
        stretch << ") 1))))";
    }
    stretch.str("(begin " + stretch.str() + ")");
    if (!festival_eval_command(stretch.str().c_str())) throw fail("cannot set Duration_Stretch");
    if (!festival_eval_command(("(set! mofrag_utt (Utterance Text " + scheme_string(text) + "))").c_str()))
        throw fail("cannot make an utterance");
    if (!festival_eval_command(kFrontEnd)) throw fail("text analysis failed");

    EST_Utterance* utt = utterance(siod_get_lval("mofrag_utt", nullptr));
    if (!utt || !utt->relation_present("Segment")) throw fail("no segments");
    auto read_segments = [&] {
        u.phones.clear();
        u.words.clear();
        double t = 0;
        bool any_speech = false;
        for (EST_Item* s = utt->relation("Segment")->head(); s; s = inext(s)) {
            const double end = s->F("end");
            const std::string name = s->name().str();
            if (!(end > t) || !std::isfinite(end)) continue;  // zero-length phones carry no time
            u.phones.push_back({name, t, end});
            t = end;
            if (name != f.silence) any_speech = true;
        }
        if (!any_speech) throw fail("nothing to say (no words)");
        if (utt->relation_present("Word")) {
            for (EST_Item* w = utt->relation("Word")->head(); w; w = inext(w)) {
                const double start = ffeature(w, "word_start").Float();
                const double end = ffeature(w, "word_end").Float();
                if (end > start) u.words.push_back({w->name().str(), start, end});
            }
        }
    };
    read_segments();

    if (options.audio) {
        // Festival crashes in Wave_Synth on an utterance without segments; checked above.
        if (!festival_eval_command("(Wave_Synth mofrag_utt)")) throw fail("waveform synthesis failed");
        utt = utterance(siod_get_lval("mofrag_utt", nullptr));
        // An HTS voice decides the durations while it synthesises (its own duration model
        // and speed), and writes them back into the segments: those are the times the audio has.
        if (f.hts) {
            if (!utt || !utt->relation_present("Segment")) throw fail("no segments after synthesis");
            read_segments();
        }
        EST_Item* wi = utt->relation_present("Wave") ? utt->relation("Wave")->head() : nullptr;
        if (!wi || !wi->f_present("wave")) throw fail("no waveform");
        EST_Wave* w = wave(wi->f("wave"));
        if (!w || w->num_samples() <= 0 || w->sample_rate() <= 0) throw fail("empty waveform");
        u.audio.sample_rate = w->sample_rate();
        u.audio.channels = 1;
        const int n = w->num_samples();
        u.audio.samples.resize(static_cast<size_t>(n));
        for (int i = 0; i < n; ++i) u.audio.samples[static_cast<size_t>(i)] = w->a(i, 0) / 32768.0f;
        // The diphone synthesiser places pitch periods, so the waveform overshoots the last
        // segment end by a few tens of ms (or falls short). Make the two agree at the sample:
        // stretch the final pause over the tail, or pad silence after it.
        const double audio_end = u.audio.duration_s();
        if (audio_end >= u.phones.back().start_s + 1e-3) {
            u.phones.back().end_s = audio_end;
        } else {
            const auto want = static_cast<size_t>(std::llround(u.phones.back().end_s * u.audio.sample_rate));
            u.audio.samples.resize(want, 0.0f);
            u.phones.back().end_s = u.audio.duration_s();
        }
        for (auto& word : u.words) word.end_s = std::min(word.end_s, u.phones.back().end_s);
    }
    festival_eval_command("(set! mofrag_utt nil)");
    u.log = capture.stop();
    return u;
}

// Appends piece `p` to `u`: times shifted to follow it, the silence where they meet merged.
void append_piece(Utterance& u, Utterance&& p, const std::string& silence) {
    if (u.phones.empty()) {
        const std::string text = u.text;
        u = std::move(p);
        u.text = text;
        return;
    }
    const double off = u.duration_s();
    size_t first = 0;
    if (u.phones.back().label == silence && !p.phones.empty() && p.phones.front().label == silence) {
        u.phones.back().end_s = off + p.phones.front().end_s;
        first = 1;
    }
    for (size_t i = first; i < p.phones.size(); ++i)
        u.phones.push_back({p.phones[i].label, p.phones[i].start_s + off, p.phones[i].end_s + off});
    for (const auto& w : p.words) u.words.push_back({w.label, w.start_s + off, w.end_s + off});
    if (u.audio.samples.empty()) {
        u.audio = std::move(p.audio);
    } else if (!p.audio.samples.empty()) {
        MOFRAG_ASSERT(p.audio.sample_rate == u.audio.sample_rate && p.audio.channels == u.audio.channels);
        u.audio.samples.insert(u.audio.samples.end(), p.audio.samples.begin(), p.audio.samples.end());
    }
    u.log += p.log;
}

}  // namespace

namespace {
bool is_name(const std::string& s, bool allow_quote) {
    if (s.empty()) return false;
    for (char c : s) {
        const auto u = static_cast<unsigned char>(c);
        if (!(std::isalnum(u) || c == '_' || (allow_quote && (c == '\'' || c == '-' || c == '.')))) return false;
    }
    return true;
}
}  // namespace

bool SpeakOptions::valid(std::string* why) const {
    if (!(duration_stretch > 0.2 && duration_stretch <= 5.0)) {
        if (why) *why = "duration_stretch must be in (0.2, 5], got " + std::to_string(duration_stretch);
        return false;
    }
    if (!is_name(voice, false)) {
        if (why) *why = "a Festival voice name has letters, digits and '_' only, got \"" + voice + "\"";
        return false;
    }
    for (const auto& [word, phones] : pronunciations) {
        if (!is_name(word, true) || phones.empty()) {
            if (why) *why = "a pronunciation needs a word (letters, digits, ' - .) and phones, got \"" + word + "\"";
            return false;
        }
        for (const auto& p : phones)
            if (!is_name(p, false)) {
                if (why) *why = "pronunciation of \"" + word + "\": bad phone name \"" + p + "\"";
                return false;
            }
    }
    return true;
}

Utterance speak(const std::string& text, const SpeakOptions& options) {
    std::string why;
    if (!options.valid(&why)) throw UsageError(why);
    if (trimmed(text).empty()) throw Error("Festival cannot speak an empty text");
    SpeakableText st = speakable_text(text);
    if (trimmed(st.ascii).empty())
        throw Error("Festival cannot speak \"" + text + "\": no letters it knows" +
                    (st.warnings.empty() ? std::string() : " (" + st.warnings.front() + ")"));
    const std::vector<std::string> pieces = speech_pieces(st.ascii);
    Utterance u;
    festival_thread().run([&] {
        ensure_initialised();
        select_voice(options.voice);
        for (const auto& piece : pieces) append_piece(u, speak_on_thread(piece, options), festival().silence);
    });
    u.text = text;
    u.warnings = std::move(st.warnings);
    return u;
}

std::vector<std::string> phones_for(const std::string& text) {
    SpeakOptions o;
    o.audio = false;
    std::vector<std::string> out;
    for (const auto& p : speak(text, o).phones) out.push_back(p.label);
    return out;
}

std::vector<std::string> phone_set() {
    std::vector<std::string> out;
    festival_thread().run([&] {
        ensure_initialised();
        out = festival().phones;
    });
    return out;
}

bool in_lexicon(const std::string& word, const std::string& voice) {
    SpeakOptions o;
    o.voice = voice;
    std::string why;
    if (!o.valid(&why)) throw UsageError(why);
    bool found = false;
    festival_thread().run([&] {
        ensure_initialised();
        select_voice(voice);
        ConsoleCapture capture;
        found = festival_eval_command(("(set! mofrag_lex (lex.lookup_all " + scheme_string(word) + "))").c_str()) &&
                siod_get_lval("mofrag_lex", nullptr) != NIL;
        festival_eval_command("(set! mofrag_lex nil)");
    });
    return found;
}

std::string silence_phone() {
    std::string out;
    festival_thread().run([&] {
        ensure_initialised();
        out = festival().silence;
    });
    return out;
}

}  // namespace mofrag::tts
