#include "sim/corpus.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <exception>
#include <fstream>
#include <mutex>
#include <nlohmann/json.hpp>
#include <thread>

#include "core/error.h"
#include "replay/c3d.h"
#include "replay/layout_json.h"
#include "replay/text_lines.h"
#include "sim/general_set.h"
#include "replay/textgrid.h"
#include "replay/wav.h"
#include "sim/grammar.h"
#include "sim/detail/perform.h"
#include "tts/festival.h"
#include "tts/text.h"

namespace mofrag::sim {

namespace fs = std::filesystem;
using nlohmann::json;

bool CorpusOptions::valid(std::string* why) const {
    auto bad = [&](const std::string& m) {
        if (why) *why = m;
        return false;
    };
    if (out.empty()) return bad("an output folder is needed (--out DIR)");
    if (set != "time" && set != "general") return bad("--set must be time or general, got '" + set + "'");
    if (!text && set == "time" && (sentences < 1 || sentences > 2304)) return bad("--sentences must be 1..2304");
    if (!text && set == "general" && (sentences < 1 || sentences > static_cast<int>(harvard_sentences().size())))
        return bad("--sentences must be 1.." + std::to_string(harvard_sentences().size()) + " with --set general");
    if (threads < 0 || threads > 256) return bad("--threads must be 0..256");
    if (rig.empty()) return bad("--rig must be 'procedural' or a folder");
    return actor.valid(why);
}

namespace {

std::vector<std::string> read_prompts(const fs::path& path) {
    std::vector<std::string> out;
    for (const auto& l : replay::read_text_lines(path, "prompts", tts::kMaxPromptChars)) {
        const std::string& line = l.text;
        auto b = line.find_first_not_of(" \t\r");
        if (b == std::string::npos || line[b] == '#') continue;
        auto e = line.find_last_not_of(" \t\r");
        out.push_back(line.substr(b, e - b + 1));
    }
    if (out.empty()) throw FormatError(path, "no prompts (one a line; '#' starts a comment)");
    return out;
}

void write_text(const fs::path& path, const std::string& text) {
    std::ofstream out(path, std::ios::binary);
    if (!out) throw IoError(path, "cannot create the file");
    out << text;
    if (!out) throw IoError(path, "write failed");
}

json style_json(const ActorStyle& s) {
    return {{"duration_stretch", s.duration_stretch}, {"strength", s.strength},     {"jaw_gain", s.jaw_gain},
            {"round_gain", s.round_gain},             {"asymmetry", s.asymmetry},   {"dynamics_scale", s.dynamics_scale},
            {"timing_jitter_s", s.timing_jitter_s},   {"brow_raise", s.brow_raise}, {"seed", s.seed}};
}

const char* kind_name(Imperfection::Kind k) {
    switch (k) {
        case Imperfection::Kind::Spike: return "spike";
        case Imperfection::Kind::Swap: return "swap";
        case Imperfection::Kind::Gap: return "gap";
    }
    return "?";
}

void write_take_files(const fs::path& dir, const std::string& name, const SimTake& t) {
    replay::write_c3d(dir / (name + ".c3d"), t.capture);
    if (t.capture.audio) replay::write_wav(dir / (name + ".wav"), *t.capture.audio);
    replay::write_textgrid(dir / (name + ".TextGrid"),
                           replay::textgrid_from_segments(t.capture.phones, t.capture.words,
                                                          std::max(t.capture.duration_s(),
                                                                   t.capture.phones.empty() ? 0.0 : t.capture.phones.back().end_s)));
    replay::write_c3d(dir / "truth" / (name + ".c3d"), t.truth);

    json w;
    w["rate_hz"] = t.truth.rate_hz;
    w["channels"] = articulation_channels();
    json frames = json::array();
    for (Eigen::Index f = 0; f < t.weights.rows(); ++f) {
        json row = json::array();
        for (Eigen::Index c = 0; c < t.weights.cols(); ++c) row.push_back(t.weights(f, c));
        frames.push_back(std::move(row));
    }
    w["weights"] = std::move(frames);
    json poses = json::array();
    for (const auto& T : t.head_pose) {
        json row = json::array();
        for (int r = 0; r < 3; ++r)
            for (int c = 0; c < 4; ++c) row.push_back(T(r, c));
        poses.push_back(std::move(row));
    }
    w["head_pose"] = std::move(poses);
    w["head_pose_doc"] = "per frame the rows of the 3x4 rigid transform head space -> capture space (mm)";
    write_text(dir / "truth" / (name + ".weights.json"), w.dump() + "\n");

    json imp = json::array();
    for (const auto& i : t.imperfections) {
        json e = {{"kind", kind_name(i.kind)},
                  {"marker", t.capture.layout[i.marker].name},
                  {"frame", i.frame},
                  {"frames", i.frames}};
        if (i.other >= 0) e["other"] = t.capture.layout[i.other].name;
        imp.push_back(std::move(e));
    }
    write_text(dir / "truth" / (name + ".imperfections.json"), json({{"imperfections", imp}}).dump(1) + "\n");
}

}  // namespace

CorpusSummary write_corpus(const CorpusOptions& options, const std::function<void(int, int)>& progress) {
    std::string why;
    if (!options.valid(&why)) throw UsageError(why);
    const FaceRig rig = rig_from_spec(options.rig, options.layout);
    // Choosing grammar sentences first runs Festival's front end over the whole grammar: the
    // first `lead` steps of the progress.
    std::vector<std::string> sentences;
    int lead = 0;
    if (options.text) {
        sentences = read_prompts(*options.text);
    } else if (options.set == "general") {
        const auto& all = harvard_sentences();
        sentences.assign(all.begin(), all.begin() + options.sentences);
    } else {
        lead = static_cast<int>(grammar_sentences().size());
        grammar_phones([&](int done, int) {
            if (progress) progress(done, lead + 2 * options.sentences);
        });
        sentences = choose_sentences(options.sentences, options.seed);
    }
    const int n = static_cast<int>(sentences.size());

    // Festival is one process-wide engine: speak every prompt on this thread first.
    std::vector<ActorStyle> styles(static_cast<size_t>(n));
    std::vector<tts::Utterance> spoken(static_cast<size_t>(n));
    const int total = lead + 2 * n;
    for (int k = 0; k < n; ++k) {
        styles[static_cast<size_t>(k)] = sample_style(options.seed * 1000003ull + static_cast<std::uint64_t>(k));
        tts::SpeakOptions so;
        so.duration_stretch = styles[static_cast<size_t>(k)].duration_stretch;
        const std::string& s = sentences[static_cast<size_t>(k)];
        try {
            spoken[static_cast<size_t>(k)] = tts::speak(festival_text(s), so);
        } catch (const Error& e) {
            throw Error("prompt " + std::to_string(k + 1) + ": " + e.what());
        }
        const auto& u = spoken[static_cast<size_t>(k)];
        if (u.phones.empty())
            throw Error("Festival cannot speak prompt " + std::to_string(k + 1) + " \"" + s + "\": no phones");
        for (const auto& p : u.phones)
            if (!phone_target(p.label))
                throw Error("prompt " + std::to_string(k + 1) + ": Festival phone '" + p.label + "' has no articulation target");
        if (progress) progress(lead + k + 1, total);
    }

    // The folder once every prompt is spoken: a prompt that fails leaves nothing behind.
    std::error_code ec;
    fs::create_directories(options.out / "truth", ec);
    if (ec) throw IoError(options.out, "cannot create the output folder: " + ec.message());

    // Motion and files in parallel; every take depends only on its own seed.
    std::vector<std::int64_t> frames(static_cast<size_t>(n), 0);
    std::vector<json> take_json(static_cast<size_t>(n));
    std::atomic<int> next{0}, done{0};
    std::exception_ptr failure;
    std::atomic<bool> failed{false};
    std::mutex failure_mutex;
    auto worker = [&] {
        for (;;) {
            const int k = next.fetch_add(1);
            if (k >= n) return;
            try {
                const auto& u = spoken[static_cast<size_t>(k)];
                const std::string& s = sentences[static_cast<size_t>(k)];
                SimTake t = perform(rig, s, u.phones, merge_words(u.words, sentence_words(s)), u.audio,
                                    styles[static_cast<size_t>(k)], options.actor);
                const std::string name = take_name(k);
                write_take_files(options.out, name, t);
                frames[static_cast<size_t>(k)] = t.capture.frame_count();
                int gaps = 0, spikes = 0, swaps = 0;
                for (const auto& i : t.imperfections)
                    (i.kind == Imperfection::Kind::Gap ? gaps : i.kind == Imperfection::Kind::Spike ? spikes : swaps)++;
                take_json[static_cast<size_t>(k)] = {
                    {"name", name},
                    {"text", s},
                    {"spoken_text", festival_text(s)},
                    {"frames", t.capture.frame_count()},
                    {"duration_s", u.duration_s()},
                    {"style", style_json(t.style)},
                    {"phones", t.capture.phones.size()},
                    {"imperfections", {{"gaps", gaps}, {"spikes", spikes}, {"swaps", swaps}}},
                    {"files",
                     {name + ".c3d", name + ".wav", name + ".TextGrid", "truth/" + name + ".c3d",
                      "truth/" + name + ".weights.json", "truth/" + name + ".imperfections.json"}}};
            } catch (...) {
                std::lock_guard<std::mutex> lock(failure_mutex);
                if (!failure) failure = std::current_exception();
                failed.store(true);
                next.store(n);
            }
            done.fetch_add(1);
        }
    };
    int threads = options.threads > 0 ? options.threads : static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
    threads = std::min(threads, std::max(1, n));
    std::vector<std::thread> pool;
    for (int i = 0; i < threads; ++i) pool.emplace_back(worker);
    while (done.load() < n && !failed.load()) {
        if (progress) progress(lead + n + done.load(), total);
        std::this_thread::sleep_for(std::chrono::milliseconds(50));
        if (next.load() >= n && done.load() >= n) break;
    }
    for (auto& t : pool) t.join();
    if (failure) std::rethrow_exception(failure);
    if (progress) progress(total, total);

    // Layout (with groups and vertex binding) for the corpus reader, and the manifest.
    replay::write_layout_json(options.out / "layout.json", rig.layout);
    CorpusSummary sum;
    sum.out = options.out;
    sum.rig = rig.name;
    sum.takes = n;
    sum.markers = rig.layout.size();
    const Eigen::MatrixXd M = channel_to_shape_matrix(rig);
    for (Eigen::Index c = 0; c < M.cols(); ++c)
        if (M.col(c).cwiseAbs().sum() == 0) sum.unused_channels.push_back(articulation_channels()[static_cast<size_t>(c)]);
    json markers = json::array();
    int jig = 0;
    for (const auto& m : rig.layout.markers()) {
        json e = {{"name", m.name}, {"group", std::string(group_name(m.group))}};
        if (m.vertex) e["vertex"] = *m.vertex;
        else {
            e["rest_mm"] = {rig.jig_rest(jig, 0), rig.jig_rest(jig, 1), rig.jig_rest(jig, 2)};
            ++jig;
        }
        markers.push_back(std::move(e));
    }
    json manifest;
    manifest["actor"] = {{"name", "mofrag synthetic actor"},
                         {"rate_hz", options.actor.rate_hz},
                         {"head_rotation_deg", options.actor.head.rotation_deg},
                         {"head_translation_mm", options.actor.head.translation_mm},
                         {"noise_mm", options.actor.capture.noise_mm},
                         {"spike_rate", options.actor.capture.spike_rate},
                         {"swap_rate", options.actor.capture.swap_rate},
                         {"gap_rate_hz", options.actor.capture.gap_rate_hz},
                         {"gap_frames", {options.actor.capture.gap_min_frames, options.actor.capture.gap_max_frames}},
                         {"voice", "kal_diphone"}};
    manifest["rig"] = {{"name", options.rig == "procedural" ? std::string("procedural") : options.rig},
                       {"vertices", rig.neutral.vertex_count()},
                       {"shapes", rig.shape_names},
                       {"unused_channels", sum.unused_channels}};
    manifest["seed"] = options.seed;
    manifest["source"] = options.text ? "text file" : options.set == "general" ? "IEEE Harvard sentences" : "time-domain grammar";
    manifest["rate_hz"] = options.actor.rate_hz;
    manifest["channels"] = articulation_channels();
    manifest["layout"] = {{"file", "layout.json"}, {"markers", markers}};
    manifest["takes"] = take_json;
    write_text(options.out / "manifest.json", manifest.dump(1) + "\n");

    for (int k = 0; k < n; ++k) {
        sum.names.push_back(take_name(k));
        sum.frames += frames[static_cast<size_t>(k)];
        sum.seconds += spoken[static_cast<size_t>(k)].duration_s();
    }
    return sum;
}

}  // namespace mofrag::sim
