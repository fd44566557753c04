// mofrag synth "TEXT" --corpus DIR --out OUT_DIR: new speech animated from corpus fragments.
#include <fstream>
#include <iostream>
#include <nlohmann/json.hpp>

#include "app/commands.h"
#include "core/error.h"
#include "core/progress.h"
#include "deform/deformer.h"
#include "replay/layout_json.h"
#include "replay/obj.h"
#include "replay/pc2.h"
#include "sim/face_rig.h"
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
    std::string select = "greedy", blend = "cosine", missing = "error";
    double overlap = 0.5, stretch = 1.0;
    std::string mesh, layout, rig;
    bool json = false;
};

// A face to drive: mesh plus the markers bound to it and their rest positions.
struct Face {
    Mesh mesh;
    MarkerLayout layout;
    Positions rest;
};

Face load_face(const SynthArgs& a) {
    Face f;
    std::vector<MarkerInfo> markers;
    std::vector<Eigen::RowVector3d> rest;
    if (!a.rig.empty()) {
        if (a.rig != "procedural") throw UsageError("--rig supports 'procedural' (use --mesh/--layout for other faces)");
        const auto rig = sim::procedural_rig();
        f.mesh = rig.neutral;
        int jig = 0;
        for (const auto& m : rig.layout.markers()) {
            if (m.vertex) {
                markers.push_back(m);
                rest.push_back(rig.neutral.V.row(*m.vertex));
            } else if (m.group == MarkerGroup::Jig && jig < rig.jig_rest.rows()) {
                markers.push_back(m);
                rest.push_back(rig.jig_rest.row(jig++));
            }
        }
    } else {
        if (a.layout.empty()) throw UsageError("--mesh needs --layout LAYOUT.json (markers bound to mesh vertices)");
        f.mesh = replay::read_obj(a.mesh);
        const auto layout = replay::read_layout_json(a.layout);
        for (const auto& m : layout.markers()) {
            if (!m.vertex) continue;
            if (*m.vertex < 0 || *m.vertex >= f.mesh.vertex_count())
                throw FormatError(a.layout, "marker " + m.name + " is bound to vertex " + std::to_string(*m.vertex) +
                                                ", the mesh has " + std::to_string(f.mesh.vertex_count()));
            markers.push_back(m);
            rest.push_back(f.mesh.V.row(*m.vertex));
        }
    }
    f.layout = MarkerLayout(markers);
    f.rest.resize(static_cast<Eigen::Index>(rest.size()), 3);
    for (size_t i = 0; i < rest.size(); ++i) f.rest.row(static_cast<Eigen::Index>(i)) = rest[i];
    return f;
}

// Writes STEM.pc2: the face driven by the synthesised markers (by name).
fs::path write_face(const Face& face, const synth::SynthResult& r, const fs::path& out_dir, const std::string& stem) {
    const auto map = name_mapping(r.take.layout, face.layout);
    std::vector<MarkerInfo> used;
    std::vector<int> rows, src;
    for (int i = 0; i < face.layout.size(); ++i)
        if (map[static_cast<size_t>(i)] >= 0) {
            used.push_back(face.layout[i]);
            rows.push_back(i);
            src.push_back(map[static_cast<size_t>(i)]);
        }
    if (used.size() < 3) throw Error("the corpus markers and the face share fewer than 3 marker names");
    Positions rest(static_cast<Eigen::Index>(rows.size()), 3);
    for (size_t k = 0; k < rows.size(); ++k) rest.row(static_cast<Eigen::Index>(k)) = face.rest.row(rows[k]);
    const MarkerLayout layout(used);
    auto deformer = deform::make_deformer(deform::Method::Bids, face.mesh, layout, rest);
    const fs::path path = out_dir / (stem + ".pc2");
    replay::Pc2Writer pc2(path, face.mesh.vertex_count());
    Eigen::MatrixX3d V(face.mesh.vertex_count(), 3);
    Positions P(static_cast<Eigen::Index>(src.size()), 3);
    std::vector<SampleState> state(src.size(), SampleState::Measured);
    for (const auto& frame : r.take.frames) {
        for (size_t k = 0; k < src.size(); ++k) P.row(static_cast<Eigen::Index>(k)) = frame.P.row(src[k]);
        deformer->deform(P, state, V);
        pc2.write(V);
    }
    pc2.close();
    return path;
}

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
    std::optional<Face> face;
    if (!a.mesh.empty() || !a.rig.empty()) face = load_face(a);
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
        fs::path pc2;
        const auto files = synth::write_synth_outputs_atomically(a.out, stem, r, [&](const fs::path& dir) {
            if (face) pc2 = a.out / write_face(*face, r, dir, stem).filename();
        });
        nlohmann::json j{{"text", texts[i]}, {"c3d", files.c3d.string()}, {"wav", files.wav.string()},
                         {"textgrid", files.textgrid.string()}, {"units_json", files.units_json.string()},
                         {"frames", r.take.frame_count()}, {"duration_s", r.take.duration_s()},
                         {"units", r.units.size()}, {"joins", r.join_times_s.size()}};
        if (face) j["pc2"] = pc2.string();
        if (!target.warnings.empty()) j["warnings"] = target.warnings;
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
                    "a diphone the corpus lacks: error (name it) or fallback (single-phone units joined at the boundary)");
    sub->add_option("--stretch", a->stretch, "Festival duration stretch (> 1 speaks slower)");
    sub->add_option("--mesh", a->mesh, "neutral face OBJ to deform (needs --layout)");
    sub->add_option("--layout", a->layout, "layout JSON binding marker names to --mesh vertices");
    sub->add_option("--rig", a->rig, "built-in face to deform: procedural");
    sub->add_flag("--json", a->json, "print the written files as JSON");
    sub->callback([&run, a] { run = [a]() -> int { return run_synth(*a); }; });
}

}  // namespace mofrag::app
