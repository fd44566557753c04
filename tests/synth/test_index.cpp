#include <gtest/gtest.h>

#include <random>
#include <set>

#include "core/error.h"
#include "synth/prompt_suggest.h"
#include "synth/select.h"
#include "synth/suffix_array.h"
#include "synth/synthetic_corpus.h"
#include "synth/unit_database.h"
#include "tests/support/test_support.h"

using namespace mofrag;
using namespace mofrag::synth;

namespace {

// Brute force: number of positions where `p` occurs in `text`.
int brute_count(const std::vector<std::int32_t>& text, const std::vector<std::int32_t>& p) {
    int c = 0;
    for (size_t i = 0; i + p.size() <= text.size(); ++i)
        if (std::equal(p.begin(), p.end(), text.begin() + static_cast<long>(i))) ++c;
    return c;
}

}  // namespace

TEST(SuffixArray, SortedAndLcpExactOnRandomTexts) {
    std::mt19937 rng(7);
    for (int trial = 0; trial < 30; ++trial) {
        std::vector<std::int32_t> text(static_cast<size_t>(1 + rng() % 300));
        const int alphabet = 1 + static_cast<int>(rng() % 5);
        for (auto& s : text) s = static_cast<std::int32_t>(rng() % alphabet);
        SuffixArray sa(text);
        ASSERT_TRUE(sa.valid()) << "trial " << trial;
        for (int q = 0; q < 20; ++q) {
            std::vector<std::int32_t> p(static_cast<size_t>(1 + rng() % 6));
            for (auto& s : p) s = static_cast<std::int32_t>(rng() % alphabet);
            EXPECT_EQ(sa.find(p).size(), brute_count(text, p));
            // Longest occurring prefix agrees with brute force.
            size_t longest = 0;
            for (size_t l = 1; l <= p.size(); ++l)
                if (brute_count(text, std::vector<std::int32_t>(p.begin(), p.begin() + static_cast<long>(l))) > 0) longest = l;
                else break;
            EXPECT_EQ(sa.prefix_ranges(p).size(), longest);
        }
    }
}

TEST(UnitDatabase, FindsEveryOccurrenceAndNeverCrossesTakes) {
    SyntheticCorpusOptions o;
    o.sentences = 30;
    auto takes = synthetic_corpus(o);
    const auto db = UnitDatabase::build(synthetic_layout(o.markers), o.rate_hz, takes);
    // Brute-force every diphone and triphone of every take.
    for (int k = 0; k < db.take_count(); ++k) {
        const auto ids = db.take_phone_ids(k);
        for (size_t i = 0; i + 3 <= ids.size(); i += 3) {
            std::vector<std::int32_t> p(ids.begin() + static_cast<long>(i), ids.begin() + static_cast<long>(i) + 3);
            int expect = 0;
            for (int j = 0; j < db.take_count(); ++j) {
                const auto o2 = db.take_phone_ids(j);
                for (size_t a = 0; a + 3 <= o2.size(); ++a)
                    if (std::equal(p.begin(), p.end(), o2.begin() + static_cast<long>(a))) ++expect;
            }
            const auto occ = db.find(p);
            EXPECT_EQ(static_cast<int>(occ.size()), expect);
            for (const auto& oc : occ) {
                const auto o2 = db.take_phone_ids(oc.take);
                ASSERT_LE(oc.first_phone + 3, static_cast<int>(o2.size()));
                EXPECT_TRUE(std::equal(p.begin(), p.end(), o2.begin() + oc.first_phone));
            }
        }
    }
}

TEST(UnitDatabase, FindUnitReturnsTheLongestMatch) {
    SyntheticCorpusOptions o;
    o.sentences = 120;
    auto takes = synthetic_corpus(o);
    const auto db = UnitDatabase::build(synthetic_layout(o.markers), o.rate_hz, takes);
    const auto sentences = grammar_sentences();
    std::mt19937 rng(3);
    for (int q = 0; q < 40; ++q) {
        const auto t = synthetic_take("q", sentences[rng() % sentences.size()], o, 1000 + static_cast<unsigned>(q));
        const auto ids = target_ids(db, t.phones);
        for (size_t start = 0; start + 1 < ids.size(); start += 4) {
            std::span<const std::int32_t> tail(ids.data() + start, ids.size() - start);
            // Brute force over every take and offset.
            size_t best = 0;
            for (int k = 0; k < db.take_count(); ++k) {
                const auto s = db.take_phone_ids(k);
                for (size_t a = 0; a < s.size(); ++a) {
                    size_t l = 0;
                    while (a + l < s.size() && l < tail.size() && s[a + l] == tail[l]) ++l;
                    best = std::max(best, l);
                }
            }
            EXPECT_EQ(db.prefix_ranges(tail).size(), best);
        }
        // Greedy FIND-UNIT: each unit is the longest match from its start within the target.
        const auto units = select_units(db, t.phones, t.words, SelectMethod::Greedy, {});
        for (const auto& u : units) {
            std::span<const std::int32_t> tail(ids.data() + u.target_first, ids.size() - static_cast<size_t>(u.target_first));
            EXPECT_EQ(u.length, static_cast<int>(db.prefix_ranges(tail).size()));
            const auto src = db.take_phone_ids(u.source.take);
            EXPECT_TRUE(std::equal(src.begin() + u.source.first_phone, src.begin() + u.source.first_phone + u.length,
                                   ids.begin() + u.target_first));
        }
        EXPECT_EQ(units.front().target_first, 0);
        EXPECT_EQ(units.back().target_first + units.back().length, static_cast<int>(ids.size()));
    }
}

TEST(UnitDatabase, SaveLoadRoundTrip) {
    SyntheticCorpusOptions o;
    o.sentences = 12;
    const auto db = UnitDatabase::build(synthetic_layout(o.markers), o.rate_hz, synthetic_corpus(o));
    const auto path = test::temp_dir("mfdb") / "units.mfdb";
    db.save(path);
    const auto back = UnitDatabase::load(path);
    ASSERT_EQ(back.take_count(), db.take_count());
    EXPECT_EQ(back.index().sa(), db.index().sa());
    EXPECT_EQ(back.index().lcp(), db.index().lcp());
    EXPECT_EQ(back.layout().names(), db.layout().names());
    for (int k = 0; k < db.take_count(); ++k) {
        EXPECT_EQ(back.takes()[k].X, db.takes()[k].X);
        EXPECT_EQ(back.takes()[k].phones, db.takes()[k].phones);
    }
    // A truncated file is a FormatError, not a crash.
    std::filesystem::resize_file(path, std::filesystem::file_size(path) / 2);
    EXPECT_THROW(UnitDatabase::load(path), FormatError);
}

TEST(UnitDatabase, CoverageCountsDiphones) {
    SyntheticCorpusOptions o;
    o.sentences = 5;
    auto takes = synthetic_corpus(o);
    const auto db = UnitDatabase::build(synthetic_layout(o.markers), o.rate_hz, takes);
    std::set<std::pair<std::string, std::string>> expect;
    int total = 0;
    for (const auto& t : db.takes())
        for (size_t j = 0; j + 1 < t.phones.size(); ++j, ++total) expect.insert({t.phones[j].label, t.phones[j + 1].label});
    const auto c = db.coverage({"pau", "zh", "dh", "ax"});
    EXPECT_EQ(c.distinct_diphones, static_cast<int>(expect.size()));
    EXPECT_EQ(c.diphones, total);
    EXPECT_EQ(c.missing_phones, std::vector<std::string>{"zh"});
    EXPECT_EQ(c.possible_diphones, 15);
}

TEST(UnitDatabase, BadInput) {
    SyntheticCorpusOptions o;
    o.sentences = 3;
    EXPECT_THROW(UnitDatabase::build(synthetic_layout(o.markers), o.rate_hz, {}), Error);
    auto takes = synthetic_corpus(o);
    takes[1].phones.back().end_s += 1.0;  // TextGrid longer than the motion
    try {
        UnitDatabase::build(synthetic_layout(o.markers), o.rate_hz, takes);
        FAIL() << "expected an error";
    } catch (const Error& e) {
        EXPECT_NE(std::string(e.what()).find(takes[1].name), std::string::npos) << e.what();
        EXPECT_NE(std::string(e.what()).find("does not match"), std::string::npos) << e.what();
    }
}

TEST(UnitDatabaseAppend, EqualsABuildOverAllTakes) {
    SyntheticCorpusOptions o;
    o.sentences = 12;
    o.seed = 3;
    auto takes = synthetic_corpus(o);
    std::sort(takes.begin(), takes.end(), [](const CorpusTake& a, const CorpusTake& b) { return a.name < b.name; });
    const auto layout = synthetic_layout(o.markers);
    const auto full = UnitDatabase::build(layout, o.rate_hz, takes);
    // Every other take first, then the rest appended in reverse order: the result must not
    // depend on the order takes arrive in.
    std::vector<CorpusTake> first, later;
    for (size_t k = 0; k < takes.size(); ++k) (k % 2 ? later : first).push_back(takes[k]);
    std::reverse(later.begin(), later.end());
    auto db = UnitDatabase::build(layout, o.rate_hz, first);
    db.append(later);
    ASSERT_EQ(db.take_count(), full.take_count());
    for (int k = 0; k < db.take_count(); ++k) {
        EXPECT_EQ(db.takes()[static_cast<size_t>(k)].name, full.takes()[static_cast<size_t>(k)].name);
        EXPECT_TRUE(db.takes()[static_cast<size_t>(k)].X == full.takes()[static_cast<size_t>(k)].X);
    }
    EXPECT_EQ(db.index().text(), full.index().text());
    EXPECT_EQ(db.index().sa(), full.index().sa());
    EXPECT_EQ(db.index().lcp(), full.index().lcp());
    EXPECT_EQ(db.position_scale(), full.position_scale());
    EXPECT_EQ(db.velocity_scale(), full.velocity_scale());
    // Every diphone of every take is found where it is.
    for (int k = 0; k < db.take_count(); ++k) {
        const auto ids = db.take_phone_ids(k);
        for (size_t j = 0; j + 1 < ids.size(); ++j) {
            const auto occ = db.find(ids.subspan(j, 2));
            EXPECT_NE(std::find(occ.begin(), occ.end(), Occurrence{k, static_cast<int>(j)}), occ.end());
        }
    }
}

TEST(UnitDatabaseAppend, RefusesADuplicateNameAndKeepsTheDatabase) {
    SyntheticCorpusOptions o;
    o.sentences = 4;
    auto takes = synthetic_corpus(o);
    auto db = UnitDatabase::build(synthetic_layout(o.markers), o.rate_hz, takes);
    const auto text = db.index().text();
    auto bad = takes[1];
    bad.X.conservativeResize(Eigen::NoChange, bad.X.cols() - 3);
    auto fresh = synthetic_take("zz_new", "the time is now exactly two pm", o, 99);
    EXPECT_THROW(db.append({fresh, takes[0]}), Error);  // takes[0]'s name is in the database
    fresh.name = "zz_other";
    bad.name = "zz_bad";
    EXPECT_THROW(db.append({fresh, bad}), Error);  // one marker short
    EXPECT_EQ(db.take_count(), 4);
    EXPECT_EQ(db.index().text(), text);
}

TEST(UnitDatabaseAppend, BuildInfoAndAdditionsSurviveSaveAndLoad) {
    SyntheticCorpusOptions o;
    o.sentences = 3;
    auto db = UnitDatabase::build(synthetic_layout(o.markers), o.rate_hz, synthetic_corpus(o));
    db.set_build_info({"clean", {{"jig1", Eigen::Vector3d(1.5, -2, 30)}, {"jig2", Eigen::Vector3d(0, 0.25, 7)}}});
    db.add_addition({"2026-12-18T19:00:00Z", {"a", "b"}, 40, 43, 10, 11, {"ax-b", "b-pau", "m-ax"}});
    const auto path = test::temp_dir("mfdb") / "units.mfdb";
    db.save(path);
    const auto back = UnitDatabase::load(path);
    EXPECT_EQ(back.build_info().source, "clean");
    ASSERT_EQ(back.build_info().head_frame.size(), 2u);
    EXPECT_EQ(back.build_info().head_frame.at("jig1"), Eigen::Vector3d(1.5, -2, 30));
    ASSERT_EQ(back.additions().size(), 1u);
    EXPECT_EQ(back.additions()[0].takes, (std::vector<std::string>{"a", "b"}));
    EXPECT_EQ(back.additions()[0].diphones_after, 43);
    EXPECT_EQ(back.additions()[0].new_diphones.size(), 3u);
}

TEST(SuggestPrompts, DiphonesFirstThenWordsThenContexts) {
    SyntheticCorpusOptions o;
    o.sentences = 6;
    const auto db = UnitDatabase::build(synthetic_layout(o.markers), o.rate_hz, synthetic_corpus(o));
    // "zh" and "oy" never occur in the time grammar, so every pair with them is new; "the" is
    // a word of every take.
    ASSERT_LT(db.phone_id("zh"), 0);
    ASSERT_LT(db.phone_id("oy"), 0);
    const std::vector<PromptCandidate> c = {
        {"zh, a known word", {"pau", "zh", "pau"}, {"the"}},          // pau-zh zh-pau
        {"zh, a new word", {"pau", "zh", "pau"}, {"Zzz"}},            // the same + a word
        {"oy zh", {"pau", "oy", "zh", "pau"}, {"the"}},                // pau-oy oy-zh zh-pau, context pau-oy+zh
        {"oy zh again", {"pau", "oy", "zh", "pau"}, {"the"}},          // nothing once "oy zh" is in
        {"oy twice", {"pau", "oy", "oy", "pau"}, {"the"}},             // oy-oy, oy-pau, contexts
    };
    const auto r = suggest_prompts(db, c, 0);
    ASSERT_EQ(r.picks.size(), 3u);
    // Step 1: "oy zh", "oy zh again" and "oy twice" add 3 diphones each, no word; "oy twice"
    // has 2 new syllable contexts, the others 1.
    EXPECT_EQ(r.picks[0].text, "oy twice");
    EXPECT_EQ(r.picks[0].new_diphones, (std::vector<std::string>{"oy-oy", "oy-pau", "pau-oy"}));
    EXPECT_EQ(r.picks[0].new_contexts, (std::vector<std::string>{"oy-oy+pau", "pau-oy+oy"}));
    // Step 2: "oy zh" now adds oy-zh, zh-pau and a context; the zh sentences pau-zh, zh-pau:
    // a tie on diphones that the new word breaks before any context counts.
    EXPECT_EQ(r.picks[1].text, "zh, a new word");
    EXPECT_EQ(r.picks[1].new_diphones, (std::vector<std::string>{"pau-zh", "zh-pau"}));
    EXPECT_EQ(r.picks[1].new_words, (std::vector<std::string>{"zzz"}));
    // Step 3: "oy zh" and "oy zh again" tie on everything (oy-zh, pau-oy+zh): the earlier one.
    EXPECT_EQ(r.picks[2].text, "oy zh");
    EXPECT_EQ(r.picks[2].new_diphones, (std::vector<std::string>{"oy-zh"}));
    EXPECT_EQ(r.picks[2].new_contexts, (std::vector<std::string>{"pau-oy+zh"}));
    EXPECT_EQ(r.diphones_after - r.diphones_before, 6);
    EXPECT_EQ(r.diphones_reachable, r.diphones_after);
    EXPECT_TRUE(r.missing_after.empty());
    // --count 1 stops after the first.
    EXPECT_EQ(suggest_prompts(db, c, 1).picks.size(), 1u);
}

TEST(SuggestPrompts, ContextsBreakATieOfDiphonesAndWords) {
    SyntheticCorpusOptions o;
    o.sentences = 6;
    const auto db = UnitDatabase::build(synthetic_layout(o.markers), o.rate_hz, synthetic_corpus(o));
    // After "seed", "plain" and "vowel" both add pau-zh, zh-zh and zh-pau and no word;
    // "vowel" also has "oy" between two pauses, a syllable context "seed" lacks (its diphones
    // pau-oy and oy-pau are in "seed").
    const std::vector<PromptCandidate> c = {
        {"seed", {"pau", "oy", "zh", "oy", "pau", "oy", "oy", "pau"}, {}},
        {"plain", {"pau", "zh", "zh", "pau"}, {}},
        {"vowel", {"pau", "zh", "zh", "pau", "oy", "pau"}, {}},
    };
    const auto r = suggest_prompts(db, c, 0);
    ASSERT_EQ(r.picks.size(), 2u);
    EXPECT_EQ(r.picks[0].text, "seed");
    EXPECT_EQ(r.picks[1].text, "vowel");
    EXPECT_EQ(r.picks[1].new_diphones, (std::vector<std::string>{"pau-zh", "zh-pau", "zh-zh"}));
    EXPECT_EQ(r.picks[1].new_contexts, (std::vector<std::string>{"pau-oy+pau"}));
}
