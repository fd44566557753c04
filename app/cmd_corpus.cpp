// mofrag corpus build | info | suggest | add: the unit database of a labelled corpus folder,
// prompts that extend it and new takes for it.
#include <algorithm>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <nlohmann/json.hpp>
#include <set>

#include "app/commands.h"
#include "core/error.h"
#include "core/progress.h"
#include "sim/general_set.h"
#include "sim/grammar.h"
#include "synth/corpus_build.h"
#include "synth/corpus_io.h"
#include "synth/prompt_suggest.h"
#include "replay/text_lines.h"
#include "synth/unit_database.h"
#include "tts/festival.h"
#include "tts/text.h"

namespace mofrag::app {

namespace fs = std::filesystem;

/// Unit database of a corpus folder built from its takes (synth::database_from_folder) with a
/// progress bar and its warnings on stderr.
synth::UnitDatabase corpus_database_from_folder(const fs::path& dir, const std::string& source,
                                                std::vector<Eigen::MatrixXd>* truth_out) {
    synth::resolve_source(source, false);
    std::int64_t total = 0;
    if (fs::is_directory(dir))
        for (const auto& e : fs::directory_iterator(dir))
            total += e.path().extension() == ".c3d" || e.path().extension() == ".trc";
    Progress bar("reading corpus", total);
    std::vector<std::string> warnings;
    auto db = synth::database_from_folder(dir, source, truth_out, &bar, &warnings);
    bar.finish();
    for (const auto& w : warnings) std::cerr << "mofrag: warning: " << w << '\n';
    return db;
}

/// The stored database of DIR (DIR/units.mfdb), or one built now when there is none.
synth::UnitDatabase corpus_database(const fs::path& dir) {
    const auto path = synth::database_path(dir);
    if (fs::exists(path)) return synth::UnitDatabase::load(path);
    return corpus_database_from_folder(dir, "auto", nullptr);
}

namespace {

nlohmann::json addition_json(const synth::CorpusAddition& a) {
    return {{"time_utc", a.time_utc},
            {"takes", a.takes},
            {"diphones_before", a.diphones_before},
            {"diphones_after", a.diphones_after},
            {"new_diphones", a.new_diphones},
            {"words_before", a.words_before},
            {"words_after", a.words_after}};
}

std::string coverage_json(const synth::Coverage& c, const fs::path& db,
                          const std::vector<synth::CorpusAddition>& additions = {}) {
    nlohmann::json j{{"database", db.string()}, {"takes", c.takes}, {"phones", c.phones}, {"words", c.words},
                     {"syllables", c.syllables}, {"diphones", c.diphones}, {"distinct_diphones", c.distinct_diphones},
                     {"possible_diphones", c.possible_diphones}, {"phone_set", c.phone_set},
                     {"missing_phones", c.missing_phones}, {"longest_repeat", c.longest_repeat}};
    auto present = nlohmann::json::array();
    for (const auto& [a, b] : c.present) present.push_back(a + "-" + b);
    j["present_diphones"] = present;
    auto adds = nlohmann::json::array();
    for (const auto& a : additions) adds.push_back(addition_json(a));
    j["additions"] = adds;
    return j.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
}

std::string joined(const std::vector<std::string>& v, size_t limit = 0) {
    std::string out;
    for (size_t k = 0; k < v.size() && (limit == 0 || k < limit); ++k) out += (k ? " " : "") + v[k];
    if (limit && v.size() > limit) out += " …";
    return out;
}

void print_additions(const std::vector<synth::CorpusAddition>& additions) {
    if (additions.empty()) return;
    std::cout << "  additions (corpus add):\n";
    for (const auto& a : additions) {
        std::cout << "    " << a.time_utc << "  " << a.takes.size() << (a.takes.size() == 1 ? " take" : " takes") << " ("
                  << joined(a.takes, 6) << "): diphones " << a.diphones_before << " -> " << a.diphones_after;
        if (!a.new_diphones.empty()) std::cout << " (+" << a.new_diphones.size() << ": " << joined(a.new_diphones, 12) << ")";
        std::cout << ", words " << a.words_before << " -> " << a.words_after << '\n';
    }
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

struct CorpusArgs {
    std::string dir, source = "auto", from, out, text, set;
    int top = 10;
    std::vector<std::string> takes;
    int count = 10;
    bool json = false, grammar = false, rename = false, accept = false;
};

std::vector<std::string> read_sentences(const fs::path& path) {
    if (!fs::is_regular_file(path)) throw IoError(path, "no such file of candidate sentences");
    std::vector<std::string> out;
    for (const auto& l : replay::read_text_lines(path, "sentences", tts::kMaxPromptChars)) {
        const std::string& line = l.text;
        const auto b = line.find_first_not_of(" \t\r");
        if (b == std::string::npos || line[b] == '#') continue;
        out.push_back(line.substr(b, line.find_last_not_of(" \t\r") - b + 1));
    }
    if (out.empty()) throw FormatError(path, "no sentences (one a line; '#' starts a comment)");
    return out;
}

// `corpus coverage`: how much of some running text the corpus's diphones cover.
int run_coverage(const CorpusArgs& a) {
    if (a.dir.empty() == a.set.empty()) throw UsageError("corpus coverage: give a corpus DIR or --set time|general");
    if (!a.set.empty() && a.set != "time" && a.set != "general")
        throw UsageError("--set must be time or general, got '" + a.set + "'");
    if (a.top < 0) throw UsageError("--top must be >= 0");
    if (!fs::is_regular_file(a.text)) throw IoError(a.text, "no such text file");
    std::vector<std::string> lines;
    for (const auto& l : replay::read_text_lines(a.text, "text", tts::kMaxPromptChars)) lines.push_back(l.text);
    const auto sentences = synth::running_text_sentences(lines);
    if (sentences.empty()) throw FormatError(a.text, "no sentence in it");
    Progress bar("phones", static_cast<std::int64_t>(sentences.size()));
    const auto text = synth::prompt_candidates(sentences, {}, a.text + ": sentence", &bar);
    bar.finish();
    synth::UnitSets units;
    std::string source;
    if (!a.set.empty()) {
        // A built-in set's units from Festival's phones of its sentences, as `simulate --set` labels them.
        std::vector<std::string> set = a.set == "general" ? sim::harvard_sentences() : sim::grammar_sentences();
        std::vector<std::string> spoken;
        for (const auto& s : set) spoken.push_back(a.set == "time" ? sim::spoken_text(s) : s);
        Progress sb("set phones", static_cast<std::int64_t>(set.size()));
        for (const auto& c : synth::prompt_candidates(set, spoken, "sentence", &sb)) {
            const auto u = synth::sentence_units(c.phones, c.words);
            units.diphones.insert(u.diphones.begin(), u.diphones.end());
        }
        sb.finish();
        source = "the built-in " + a.set + " set";
    } else {
        units = synth::corpus_units(corpus_database(a.dir));
        source = a.dir;
    }
    const auto c = synth::text_coverage(units, text);
    const size_t top = std::min(c.missing.size(), static_cast<size_t>(a.top));
    if (a.json) {
        auto missing = nlohmann::json::array();
        for (size_t k = 0; k < c.missing.size(); ++k) missing.push_back({{"diphone", c.missing[k].first}, {"count", c.missing[k].second}});
        nlohmann::json j{{"corpus", source},           {"text", a.text},
                         {"sentences", c.sentences},  {"corpus_diphones", units.diphones.size()},
                         {"diphone_tokens", c.diphone_tokens}, {"covered_tokens", c.covered_tokens},
                         {"token_share", c.token_share()},     {"diphone_types", c.diphone_types},
                         {"covered_types", c.covered_types},   {"type_share", c.type_share()},
                         {"missing", missing}};
        std::cout << j.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace) << '\n';
        return 0;
    }
    std::printf("%s covers %.1f%% of the diphone tokens of %s (%d of %d; %d sentences) and %.1f%% of its distinct "
                "diphones (%d of %d)\n",
                source.c_str(), 100 * c.token_share(), a.text.c_str(), c.covered_tokens, c.diphone_tokens, c.sentences,
                100 * c.type_share(), c.covered_types, c.diphone_types);
    if (top > 0) {
        std::cout << "most frequent missing:";
        for (size_t k = 0; k < top; ++k) std::cout << ' ' << c.missing[k].first << " (" << c.missing[k].second << ")";
        std::cout << '\n';
    }
    return 0;
}

int run_suggest(const CorpusArgs& a) {
    if (a.from.empty() == !a.grammar) throw UsageError("corpus suggest: give --from FILE or --grammar");
    if (a.count < 0) throw UsageError("--count must be >= 0");
    const fs::path dir = a.dir;
    // Candidates first: a bad file fails before the corpus is read.
    std::vector<std::string> texts = a.grammar ? sim::grammar_sentences() : read_sentences(a.from);
    const auto grammar = sim::grammar_sentences();
    const std::set<std::string> in_grammar(grammar.begin(), grammar.end());
    std::vector<std::string> spoken;  // grammar sentences are read as the actor reads them ("a.m.")
    for (const auto& t : texts) spoken.push_back(in_grammar.count(t) ? sim::spoken_text(t) : t);
    Progress bar("phones", static_cast<std::int64_t>(texts.size()));
    const auto candidates = synth::prompt_candidates(texts, spoken, a.grammar ? "grammar sentence" : a.from + ": line", &bar);
    bar.finish();
    const auto db = corpus_database(dir);
    const auto r = synth::suggest_prompts(db, candidates, a.count);
    if (!a.out.empty()) {
        std::ofstream out(a.out);
        if (!out) throw IoError(a.out, "cannot create");
        // The prompt is what is to be read aloud: a grammar sentence as the actor reads it
        // ("two a.m.", not the word "am"), so a reader, the simulator and the labelling of the
        // recording all say the same phones.
        for (const auto& p : r.picks) out << spoken[static_cast<size_t>(p.candidate)] << '\n';
        if (!out) throw IoError(a.out, "write failed");
    }
    if (a.json) {
        auto picks = nlohmann::json::array();
        for (size_t k = 0; k < r.picks.size(); ++k) {
            const auto& p = r.picks[k];
            picks.push_back({{"rank", k + 1}, {"candidate", p.candidate + 1}, {"text", p.text},
                             {"prompt", spoken[static_cast<size_t>(p.candidate)]},
                             {"new_diphones", p.new_diphones}, {"new_words", p.new_words},
                             {"new_contexts", p.new_contexts}, {"diphones_after", p.diphones_after},
                             {"words_after", p.words_after}, {"contexts_after", p.contexts_after}});
        }
        nlohmann::json j{{"corpus", dir.string()},
                         {"candidates", r.candidates},
                         {"before", {{"diphones", r.diphones_before}, {"words", r.words_before}, {"contexts", r.contexts_before}}},
                         {"after", {{"diphones", r.diphones_after}, {"words", r.words_after}, {"contexts", r.contexts_after}}},
                         {"diphones_reachable", r.diphones_reachable},
                         {"missing_after", r.missing_after},
                         {"picks", picks}};
        std::cout << j.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace) << '\n';
        return 0;
    }
    std::cout << "corpus " << dir.string() << ": " << r.diphones_before << " diphones, " << r.words_before << " words, "
              << r.contexts_before << " syllable contexts; with all " << r.candidates << " candidates "
              << r.diphones_reachable << " diphones\n";
    for (size_t k = 0; k < r.picks.size(); ++k) {
        const auto& p = r.picks[k];
        std::cout << "  " << k + 1 << ". \"" << p.text << "\"\n     +" << p.new_diphones.size() << " diphones";
        if (!p.new_diphones.empty()) std::cout << " (" << joined(p.new_diphones) << ")";
        std::cout << ", +" << p.new_words.size() << " words";
        if (!p.new_words.empty()) std::cout << " (" << joined(p.new_words) << ")";
        std::cout << ", +" << p.new_contexts.size() << " syllable contexts -> " << p.diphones_after << " diphones\n";
    }
    std::cout << "coverage: diphones " << r.diphones_before << " -> " << r.diphones_after << " of "
              << r.diphones_reachable << " reachable, words " << r.words_before << " -> " << r.words_after
              << ", syllable contexts " << r.contexts_before << " -> " << r.contexts_after << '\n';
    if (!r.missing_after.empty()) std::cout << "still missing: " << joined(r.missing_after, 20) << '\n';
    return 0;
}

int run_add(const CorpusArgs& a) {
    synth::AddOptions o;
    o.rename = a.rename;
    o.accept = a.accept;
    o.phone_set = voice_phone_set();
    std::vector<fs::path> takes(a.takes.begin(), a.takes.end());
    std::vector<std::string> warnings;
    const auto r = synth::add_to_corpus(a.dir, takes, o, &warnings);
    for (const auto& w : warnings) std::cerr << "mofrag: warning: " << w << '\n';
    const auto& ad = r.addition;
    if (a.json) {
        auto tj = nlohmann::json::array();
        for (const auto& t : r.takes)
            tj.push_back({{"from", t.from.string()}, {"name", t.name}, {"phones", t.phones},
                          {"duration_s", t.duration_s}, {"flagged", t.flagged}});
        nlohmann::json j = addition_json(ad);
        j["corpus"] = a.dir;
        j["database"] = synth::database_path(a.dir).string();
        j["takes"] = tj;
        j["skipped"] = r.skipped;
        j["possible_diphones"] = r.after.possible_diphones;
        std::cout << j.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace) << '\n';
        return 0;
    }
    if (r.takes.empty()) {
        std::cout << "nothing added to " << a.dir << ": it already has " << joined(r.skipped) << '\n';
        return 0;
    }
    std::cout << "added " << r.takes.size() << (r.takes.size() == 1 ? " take" : " takes") << " to " << a.dir << ":\n";
    for (const auto& t : r.takes)
        std::cout << "  " << t.name << "  (" << t.from.string() << ", " << t.phones << " phones, " << t.duration_s << " s"
                  << (t.flagged ? ", flagged, accepted" : "") << ")\n";
    std::cout << "diphones " << ad.diphones_before << " -> " << ad.diphones_after << " of " << r.after.possible_diphones;
    if (!ad.new_diphones.empty()) std::cout << ", new: " << joined(ad.new_diphones);
    std::cout << "\nwords " << ad.words_before << " -> " << ad.words_after << '\n';
    return 0;
}

}  // namespace

void add_corpus_command(CLI::App& app, Run& run) {
    auto* sub = app.add_subcommand("corpus", "Build, inspect or extend the unit database of a labelled corpus folder");
    sub->require_subcommand(1);
    auto args = std::make_shared<CorpusArgs>();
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
            std::vector<std::string> warnings;
            // One writer at a time; an add a crash interrupted is finished or undone first.
            const auto lock = synth::corpus_write_lock(dir, &warnings);
            for (const auto& w : warnings) std::cerr << "mofrag: warning: " << w << '\n';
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
            if (args->json) {
                std::cout << coverage_json(c, synth::database_path(dir), db.additions()) << '\n';
            } else {
                print_coverage(c, synth::database_path(dir));
                print_additions(db.additions());
            }
            return 0;
        };
    });

    auto* suggest = sub->add_subcommand(
        "suggest",
        "Rank candidate prompts (one a line of --from FILE, or every sentence of the built-in time grammar) "
        "greedily by the diphones they add that DIR's corpus lacks, ties by new words, then by new syllable "
        "contexts (a vowel with the phones either side); the picked sentence's units then count as covered");
    suggest->add_option("DIR", args->dir, "corpus folder (its units.mfdb, built now if absent)")->required();
    auto* from = suggest->add_option("--from", args->from, "candidate sentences, one a line ('#' starts a comment)");
    auto* grammar = suggest->add_flag("--grammar", args->grammar, "the time grammar's 2304 sentences (simulate, demo)");
    from->excludes(grammar);
    suggest->add_option("--count", args->count, "prompts to choose (0: until no candidate adds anything)")
        ->capture_default_str();
    suggest->add_option("--out", args->out, "also write the chosen prompts to this file, one a line");
    suggest->add_flag("--json", args->json, "print the choice as JSON");
    suggest->callback([&run, args] { run = [args] { return run_suggest(*args); }; });

    auto* coverage = sub->add_subcommand(
        "coverage",
        "Share of the diphones of running text (a book, a script: Festival's phones of each sentence) that a "
        "corpus has, per occurrence and per distinct diphone, and the most frequent missing ones");
    coverage->add_option("DIR", args->dir, "corpus folder (its units.mfdb, built now if absent)");
    coverage->add_option("--set", args->set, "a built-in sentence set instead of DIR: time or general (simulate --set)");
    coverage->add_option("--text", args->text, "running text, UTF-8 (paragraphs split into sentences)")->required();
    coverage->add_option("--top", args->top, "missing diphones to list")->capture_default_str();
    coverage->add_flag("--json", args->json, "print as JSON (every missing diphone with its count)");
    coverage->callback([&run, args] { run = [args] { return run_coverage(*args); }; });

    auto* add = sub->add_subcommand(
        "add",
        "Add takes (NAME.c3d with NAME.wav and NAME.TextGrid beside it) to DIR: each is made as DIR's units.mfdb "
        "was built (truth, or cleaned and stabilised into the corpus's head frame), copied in under its name and "
        "appended to units.mfdb without reading the other takes again; all or nothing");
    add->add_option("DIR", args->dir, "corpus folder with a units.mfdb")->required();
    add->add_option("TAKE", args->takes, "NAME.c3d or its stem NAME")->required();
    add->add_flag("--rename", args->rename, "add a take whose name the corpus has as NAME_2, NAME_3, …");
    add->add_flag("--accept", args->accept, "add takes that their NAME.label.json flags");
    add->add_flag("--json", args->json, "print the addition as JSON");
    add->callback([&run, args] { run = [args] { return run_add(*args); }; });
}

}  // namespace mofrag::app
