// mofrag synth "TEXT" --corpus DIR --out OUT_DIR: new speech animated from corpus fragments.
#include <fstream>
#include <iostream>
#include <nlohmann/json.hpp>

#include "app/commands.h"
#include "app/pc2_units.h"
#include "core/error.h"
#include "core/progress.h"
#include "live/faces.h"
#include "live/offline.h"
#include "synth/corpus_io.h"
#include "synth/output_files.h"
#include "synth/synthesize.h"
#include "tts/festival.h"
#include "tts/text.h"

namespace mofrag::app {

namespace fs = std::filesystem;

synth::UnitDatabase corpus_database(const fs::path& dir);  // cmd_corpus.cpp

namespace {

struct SynthArgs {
    std::string text, text_file, corpus, out, name = "synth";
    double rate = 120;
    std::string select = "greedy", blend = "cosine", missing = "fallback";
    double overlap = 0.5, stretch = 1.0;
    std::string mesh, layout, rig, binding, units = "mesh";
    bool json = false;
};

int run_synth(const SynthArgs& a) {
    std::vector<std::string> texts;
    if (!a.text_file.empty()) {
        std::ifstream in(a.text_file);
        if (!in) throw IoError(a.text_file, "cannot open");
        std::string line;
        for (int n = 1; std::getline(in, line); ++n) {
            if (const auto bad = tts::invalid_utf8_offset(line))
                throw FormatError(a.text_file, "line " + std::to_string(n) + ": not valid UTF-8 at byte " +
                                                   std::to_string(*bad) + " of the line");
            if (line.find_first_not_of(" \t\r") != std::string::npos) texts.push_back(line);
        }
        if (texts.empty()) throw UsageError(a.text_file + ": no text lines");
    }
    if (!a.text.empty()) {
        tts::speakable_text(a.text);  // UsageError for invalid UTF-8, before anything is read or written
        texts.insert(texts.begin(), a.text);
    }
    if (texts.empty()) throw UsageError("give the TEXT to speak, or --text-file FILE");
    if (!a.mesh.empty() && !a.rig.empty()) throw UsageError("--mesh and --rig are alternatives");
    synth::SynthOptions o;
    o.rate_hz = a.rate;
    const auto sel = synth::select_from_name(a.select);
    if (!sel) throw UsageError("--select must be greedy or viterbi, got '" + a.select + "'");
    o.select = *sel;
    const auto blend = synth::blend_from_name(a.blend);
    if (!blend) throw UsageError("--blend must be linear, smoothstep, cosine or exponential, got '" + a.blend + "'");
    o.blend = *blend;
    if (a.missing == "error") o.selection.missing = synth::MissingDiphone::Error;
    else if (a.missing == "fallback") o.selection.missing = synth::MissingDiphone::PhoneFallback;
    else throw UsageError("--missing must be error or fallback, got '" + a.missing + "'");
    o.selection.overlap_fraction = a.overlap;
    std::string why;
    if (!o.valid(&why)) throw UsageError(why);
    tts::SpeakOptions so;
    so.duration_stretch = a.stretch;
    if (!so.valid(&why)) throw UsageError(why);
    const auto db = corpus_database(a.corpus);
    std::shared_ptr<const deform::FaceBinding> face;
    if (!a.rig.empty() && a.rig != "procedural") throw UsageError("--rig supports 'procedural' (use --mesh/--layout for other faces)");
    if (!a.binding.empty() && !a.rig.empty()) throw UsageError("--binding and --rig are alternatives");
    if (!a.mesh.empty() || !a.rig.empty() || !a.binding.empty())
        face = live::load_face(a.rig.empty() ? "none" : a.rig, a.mesh.empty() ? std::nullopt : std::optional<fs::path>(a.mesh),
                               a.layout.empty() ? std::nullopt : std::optional<fs::path>(a.layout),
                               a.binding.empty() ? std::nullopt : std::optional<fs::path>(a.binding));
    live::Pc2Output pc2_output;
    if (face) {
        const Pc2Units units = pc2_units(a.units, a.binding.empty() ? std::nullopt : std::optional<std::string>(a.binding), a.rig == "procedural");
        if (!units.note.empty()) std::cerr << "mofrag: note: " << units.note << '\n';
        pc2_output.mm_per_unit = units.mm_per_unit;
    }
    nlohmann::json outputs = nlohmann::json::array();
    Progress bar("synthesising", static_cast<std::int64_t>(texts.size()));
    for (size_t i = 0; i < texts.size(); ++i) {
        std::string stem = a.name;
        if (texts.size() > 1) {
            char buf[32];
            std::snprintf(buf, sizeof buf, "_%03zu", i + 1);
            stem += buf;
        }
        const tts::Utterance target = tts::speak(texts[i], so);
        for (const auto& w : target.warnings) std::cerr << "mofrag: warning: " << w << '\n';
        auto r = synth::synthesize(db, target, o);
        r.take.metadata["text"] = texts[i];
        // Stand-ins: the first few named, the rest counted (--json lists every one).
        constexpr size_t kNamed = 6;
        for (size_t k = 0; k < r.stand_ins.size() && k < kNamed; ++k)
            std::cerr << "mofrag: warning: " << r.stand_ins[k].message() << '\n';
        if (r.stand_ins.size() > kNamed)
            std::cerr << "mofrag: warning: " << r.stand_ins.size() - kNamed << " more units the corpus lacks had stand-ins (--json lists them)\n";
        fs::path pc2;
        const auto files = synth::write_synth_outputs_atomically(a.out, stem, r, [&](const fs::path& dir) {
            if (!face) return;
            live::write_face_pc2(r.take, face, dir / (stem + ".pc2"), live::clean_input_options(), pc2_output);
            pc2 = fs::path(a.out) / (stem + ".pc2");
        });
        nlohmann::json j{{"text", texts[i]}, {"c3d", files.c3d.string()}, {"wav", files.wav.string()},
                         {"textgrid", files.textgrid.string()}, {"units_json", files.units_json.string()},
                         {"frames", r.take.frame_count()}, {"duration_s", r.take.duration_s()},
                         {"units", r.units.size()}, {"joins", r.join_times_s.size()}};
        if (face) j["pc2"] = pc2.string();
        if (!target.warnings.empty()) j["warnings"] = target.warnings;
        nlohmann::json stand = nlohmann::json::array();
        for (const auto& s : r.stand_ins)
            stand.push_back({{"kind", s.kind}, {"missing", s.missing}, {"used", s.used}, {"word", s.word}, {"target_phone", s.target_phone}});
        j["stand_ins"] = stand;
        outputs.push_back(j);
        if (!a.json)
            std::cout << files.c3d.string() << ": " << r.take.frame_count() << " frames, " << r.take.duration_s()
                      << " s, " << r.units.size() << " units (\"" << texts[i] << "\")\n";
        bar.update(static_cast<std::int64_t>(i + 1));
    }
    bar.finish();
    if (a.json) std::cout << nlohmann::json{{"outputs", outputs}}.dump() << '\n';
    return 0;
}

}  // namespace

void add_synth_command(CLI::App& app, Run& run) {
    auto a = std::make_shared<SynthArgs>();
    auto* sub = app.add_subcommand(
        "synth",
        "Animate new text from motion fragments of a corpus.\n"
        "Writes, in OUT_DIR, for stem NAME (--name, default \"synth\"; with several texts NAME_001, NAME_002, …):\n"
        "  NAME.c3d         markers at --rate Hz (corpus layout, mm, head space)\n"
        "  NAME.wav         Festival's audio (same duration as the motion, to one frame)\n"
        "  NAME.TextGrid    tiers \"phones\", \"words\" (Festival's) and \"units\" (TAKE:FIRST+COUNT KIND)\n"
        "  NAME.units.json  each unit's source take, phones, source and target spans, costs; the joins\n"
        "  NAME.pc2         with --mesh/--layout or --rig procedural: the deformed face per frame");
    sub->add_option("TEXT", a->text, "text to speak");
    sub->add_option("--text-file", a->text_file, "one text per line (a batch, with a progress bar)");
    sub->add_option("--corpus", a->corpus, "corpus folder (uses DIR/units.mfdb; built in memory if absent)")->required();
    sub->add_option("--out", a->out, "output folder")->required();
    sub->add_option("--name", a->name, "stem of the output files");
    sub->add_option("--rate", a->rate, "output frame rate, Hz");
    sub->add_option("--select", a->select, "unit selection: greedy (longest fragment) or viterbi");
    sub->add_option("--blend", a->blend, "join cross-fade g(u): linear, smoothstep, cosine, exponential");
    sub->add_option("--overlap", a->overlap, "join overlap as a fraction of the phone it lies in, [0, 1]");
    sub->add_option("--missing", a->missing,
                    "a unit the corpus lacks: fallback (default: a diphone becomes single-phone units joined at the "
                    "boundary, a phone gets one of its viseme class; each reported) or error (stop, naming it)");
    sub->add_option("--stretch", a->stretch, "Festival duration stretch (> 1 speaks slower)");
    sub->add_option("--mesh", a->mesh, "neutral face OBJ to deform (needs --layout)");
    sub->add_option("--layout", a->layout, "layout JSON binding marker names to --mesh vertices");
    sub->add_option("--rig", a->rig, "built-in face to deform: procedural");
    sub->add_option("--binding", a->binding, "BINDING.json from `mofrag bind`: the face to deform (the corpus's markers)");
    sub->add_option("--units", a->units, "mm | cm | m | mesh: units of NAME.pc2 (default mesh: the OBJ's own, from --binding; mm otherwise)");
    sub->add_flag("--json", a->json, "print the written files as JSON");
    sub->callback([&run, a] { run = [a]() -> int { return run_synth(*a); }; });
}

}  // namespace mofrag::app
