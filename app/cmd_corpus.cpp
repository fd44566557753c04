// mofrag corpus build DIR | corpus info DIR: the unit database of a labelled corpus folder.
#include <iostream>
#include <nlohmann/json.hpp>

#include "app/commands.h"
#include "clean/clean.h"
#include "core/error.h"
#include "core/progress.h"
#include "synth/corpus_io.h"
#include "synth/unit_database.h"
#include "tts/festival.h"

namespace mofrag::app {

namespace fs = std::filesystem;

/// Unit database of a corpus folder built from its takes: motion from truth/ ("truth"), the
/// cleaned and stabilised capture ("clean"), the capture as read ("raw"), or "auto" (truth/
/// when every take has one, else clean). `truth_out` (optional) receives per take the motion
/// to evaluate against: truth/ when present, else the database motion.
synth::UnitDatabase corpus_database_from_folder(const fs::path& dir, const std::string& source,
                                                std::vector<Eigen::MatrixXd>* truth_out) {
    if (source != "auto" && source != "truth" && source != "clean" && source != "raw")
        throw UsageError("--source must be auto, truth, clean or raw, got '" + source + "'");
    const auto folder = synth::read_corpus_folder(dir);
    bool all_truth = true;
    for (const auto& t : folder.truth) all_truth &= t.has_value();
    const std::string use = source == "auto" ? (all_truth ? "truth" : "clean") : source;
    MarkerLayout layout = folder.layout ? *folder.layout : folder.takes.front().layout;
    // Cleaned takes are stabilised each in the head frame of its own reference pose; they are
    // moved into one head frame: the one the folder declares (the built-in corpus: that of
    // truth/), else that of the first take.
    std::map<std::string, Eigen::Vector3d> head_frame;
    if (use == "clean") head_frame = synth::declared_jig_positions(dir);
    std::vector<synth::CorpusTake> takes;
    std::vector<Eigen::MatrixXd> truth;
    Progress bar("reading corpus", static_cast<std::int64_t>(folder.takes.size()));
    for (size_t k = 0; k < folder.takes.size(); ++k) {
        const Take& raw = folder.takes[k];
        const std::string& name = folder.names[k];
        if (raw.phones.empty())
            throw Error((dir / (name + ".TextGrid")).string() + ": missing, or has no \"phones\" tier");
        Take motion;
        if (use == "truth") {
            if (!folder.truth[k]) throw UsageError("--source truth: " + (dir / "truth" / (name + ".c3d")).string() + " is missing");
            motion = *folder.truth[k];
        } else if (use == "clean") {
            clean::CleanOptions co;
            co.stabilize = true;
            Take in = raw;
            if (folder.layout) clean::apply_layout(in, *folder.layout);
            auto cleaned = clean::clean(in, co);
            motion = std::move(cleaned.take);
            if (head_frame.empty()) head_frame = synth::mean_positions(motion, cleaned.report.jig);
            if (!synth::align_to_reference(motion, head_frame))
                std::cerr << "mofrag: warning: " << name
                          << ": fewer than 3 jig markers in common with the corpus's head frame; left in its own\n";
        } else {
            motion = raw;
        }
        if (std::abs(motion.rate_hz - raw.rate_hz) > 1e-6)
            throw Error(name + ": truth and capture frame rates differ");
        takes.push_back(synth::corpus_take(name, motion, raw.phones, raw.words, layout));
        if (truth_out) {
            if (folder.truth[k]) {
                Take t = *folder.truth[k];
                reorder_markers(t, layout);
                truth.push_back(synth::take_matrix(t));
            } else {
                truth.push_back(takes.back().X);
            }
        }
        bar.update(static_cast<std::int64_t>(k + 1));
    }
    bar.finish();
    auto db = synth::UnitDatabase::build(layout, folder.takes.front().rate_hz, std::move(takes));
    if (truth_out) {
        // The database may trim a frame-or-so of label overhang; keep truth the same length.
        for (int k = 0; k < db.take_count(); ++k)
            if (truth[static_cast<size_t>(k)].rows() != db.takes()[static_cast<size_t>(k)].X.rows())
                truth[static_cast<size_t>(k)].conservativeResize(db.takes()[static_cast<size_t>(k)].X.rows(), Eigen::NoChange);
        *truth_out = std::move(truth);
    }
    return db;
}

/// The stored database of DIR (DIR/units.mfdb), or one built now when there is none.
synth::UnitDatabase corpus_database(const fs::path& dir) {
    const auto path = synth::database_path(dir);
    if (fs::exists(path)) return synth::UnitDatabase::load(path);
    return corpus_database_from_folder(dir, "auto", nullptr);
}

namespace {

std::string coverage_json(const synth::Coverage& c, const fs::path& db) {
    nlohmann::json j{{"database", db.string()}, {"takes", c.takes}, {"phones", c.phones}, {"words", c.words},
                     {"syllables", c.syllables}, {"diphones", c.diphones}, {"distinct_diphones", c.distinct_diphones},
                     {"possible_diphones", c.possible_diphones}, {"phone_set", c.phone_set},
                     {"missing_phones", c.missing_phones}, {"longest_repeat", c.longest_repeat}};
    auto present = nlohmann::json::array();
    for (const auto& [a, b] : c.present) present.push_back(a + "-" + b);
    j["present_diphones"] = present;
    return j.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
}

void print_coverage(const synth::Coverage& c, const fs::path& db) {
    std::cout << "unit database " << db.string() << "\n"
              << "  takes " << c.takes << ", phones " << c.phones << ", words " << c.words << ", syllables "
              << c.syllables << ", diphones " << c.diphones << "\n"
              << "  distinct diphones " << c.distinct_diphones << " of " << c.possible_diphones << " possible ("
              << c.phone_set.size() << " phones in the set)\n"
              << "  longest repeated phone sequence " << c.longest_repeat << " phones\n";
    if (!c.missing_phones.empty()) {
        std::cout << "  phones never seen:";
        for (const auto& p : c.missing_phones) std::cout << ' ' << p;
        std::cout << '\n';
    }
}

std::vector<std::string> voice_phone_set() {
    try {
        return tts::phone_set();
    } catch (const std::exception&) {
        return {};  // no Festival: measure against the corpus's own phones
    }
}

}  // namespace

void add_corpus_command(CLI::App& app, Run& run) {
    auto* sub = app.add_subcommand("corpus", "Build or inspect the unit database of a labelled corpus folder");
    sub->require_subcommand(1);
    struct Args {
        std::string dir, source = "auto";
        bool json = false;
    };
    auto args = std::make_shared<Args>();
    auto* build = sub->add_subcommand(
        "build",
        "Read every take of DIR (NAME.c3d + NAME.wav + NAME.TextGrid with \"phones\"/\"words\" tiers; optional "
        "layout.json and truth/NAME.c3d), clean and stabilise raw takes, index every fragment by its phone "
        "sequence and store the database as DIR/units.mfdb");
    build->add_option("DIR", args->dir, "corpus folder")->required();
    build->add_option("--source", args->source,
                      "motion to index: auto (truth/ when every take has it, else clean), truth, clean, raw");
    build->add_flag("--json", args->json, "print the coverage summary as JSON");
    build->callback([&run, args] {
        run = [args]() -> int {
            const fs::path dir = args->dir;
            const auto db = corpus_database_from_folder(dir, args->source, nullptr);
            const auto path = synth::database_path(dir);
            db.save(path);
            const auto c = db.coverage(voice_phone_set());
            if (args->json) std::cout << coverage_json(c, path) << '\n';
            else print_coverage(c, path);
            return 0;
        };
    });
    auto* info = sub->add_subcommand("info", "Report the diphone coverage of DIR's unit database (built if absent)");
    info->add_option("DIR", args->dir, "corpus folder")->required();
    info->add_flag("--json", args->json, "print as JSON");
    info->callback([&run, args] {
        run = [args]() -> int {
            const fs::path dir = args->dir;
            const auto db = corpus_database(dir);
            const auto c = db.coverage(voice_phone_set());
            if (args->json) std::cout << coverage_json(c, synth::database_path(dir)) << '\n';
            else print_coverage(c, synth::database_path(dir));
            return 0;
        };
    });
}

}  // namespace mofrag::app
