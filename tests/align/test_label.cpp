#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <set>

#include <nlohmann/json.hpp>

#include "align/label.h"
#include "align/phones.h"
#include "align/recognizer.h"
#include "core/error.h"
#include "replay/textgrid.h"
#include "replay/wav.h"
#include "tests/support/test_support.h"
#include "tts/festival.h"
#include "tts/text.h"

using namespace mofrag;
namespace fs = std::filesystem;

namespace {

const std::string kPrompt = "the time is now ten past four p.m.";

std::vector<std::string> labels(const std::vector<Segment>& s) {
    std::vector<std::string> out;
    for (const auto& x : s) out.push_back(x.label);
    return out;
}

// Festival speaking `text` with silence before and after: a take with known phone timing.
Audio spoken(const std::string& text, double lead_s = 0.3, double stretch = 1.1) {
    tts::SpeakOptions o;
    o.duration_stretch = stretch;
    Audio a = tts::speak(text, o).audio;
    a.samples.insert(a.samples.begin(), static_cast<size_t>(lead_s * a.sample_rate), 0.f);
    a.samples.insert(a.samples.end(), static_cast<size_t>(0.3 * a.sample_rate), 0.f);
    return a;
}

std::string bin() { return test::mofrag_binary().string(); }

}  // namespace

// Festival's lexicon and the CMU dictionary are separate sources: a word's Festival
// pronunciation through the table must be the dictionary's.
TEST(PhoneTable, FestivalAndCmuAgreeOnWords) {
    const std::set<std::string> set_phones = [] {
        auto v = tts::phone_set();
        return std::set<std::string>(v.begin(), v.end());
    }();
    for (const auto& p : set_phones) EXPECT_NO_THROW(align::arpabet_of({p})) << p;
    for (const std::string word : {"eleven", "quarter", "afternoon", "twenty"}) {
        tts::SpeakOptions o;
        o.audio = false;
        auto u = tts::speak(word, o);
        std::vector<std::string> phones;
        for (const auto& p : u.phones) phones.push_back(p.label);
        const auto cmu = align::cmu_pronunciation(word);
        ASSERT_TRUE(cmu) << word;
        EXPECT_EQ(align::arpabet_of(phones), *cmu) << word;
    }
    EXPECT_EQ(align::festival_of("AH0"), "ax");
    EXPECT_EQ(align::festival_of("AH1"), "ah");
    EXPECT_EQ(align::festival_of("ER0"), "axr");
    EXPECT_EQ(align::festival_of("T"), "t");
    EXPECT_EQ(align::festival_of("dx"), "dx");
    EXPECT_FALSE(align::festival_of("QQ"));
    EXPECT_FALSE(align::festival_of("T1"));
}

TEST(Lexicon, ReadsArpabetAndFestivalNames) {
    const fs::path dir = test::temp_dir("lex");
    test::write_file(dir / "a.lex", "# comment\n\nZyzzlex Z IH1 Z L EH0 K S\r\nblorp b l ao r p\n");
    const auto lex = align::read_lexicon(dir / "a.lex");
    ASSERT_EQ(lex.size(), 2u);
    EXPECT_EQ(lex.at("zyzzlex"), (std::vector<std::string>{"z", "ih", "z", "l", "eh", "k", "s"}));
    EXPECT_EQ(lex.at("blorp"), (std::vector<std::string>{"b", "l", "ao", "r", "p"}));
    test::write_file(dir / "b.lex", "good G UH D\nbad B QQ D\n");
    try {
        align::read_lexicon(dir / "b.lex");
        FAIL() << "no error";
    } catch (const FormatError& e) {
        EXPECT_NE(std::string(e.what()).find("line 2"), std::string::npos) << e.what();
        EXPECT_NE(std::string(e.what()).find("QQ"), std::string::npos) << e.what();
    }
    test::write_file(dir / "c.lex", "lonely\n");
    EXPECT_THROW(align::read_lexicon(dir / "c.lex"), FormatError);
    EXPECT_THROW(align::read_lexicon(dir / "missing.lex"), IoError);
}

// A lexicon saved by an editor that writes a byte-order mark reads as one without; a byte
// that is not UTF-8 (a Latin-1 "é") is an error naming the file and the line.
TEST(Lexicon, ByteOrderMarkIsSkippedAndBadBytesNameTheLine) {
    const fs::path dir = test::temp_dir("lex_bytes");
    test::write_file(dir / "bom.lex", "\xEF\xBB\xBFzyzzlex Z IH1 Z L EH0 K S\r\nblorp b l ao r p\r\n");
    const auto lex = align::read_lexicon(dir / "bom.lex");
    ASSERT_EQ(lex.size(), 2u);
    EXPECT_EQ(lex.at("zyzzlex"), (std::vector<std::string>{"z", "ih", "z", "l", "eh", "k", "s"}));
    test::write_file(dir / "latin1.lex", "blorp b l ao r p\ncaf\xE9 K AE0 F EY1\n");
    try {
        align::read_lexicon(dir / "latin1.lex");
        FAIL() << "no error";
    } catch (const FormatError& e) {
        const std::string what = e.what();
        EXPECT_NE(what.find("latin1.lex"), std::string::npos) << what;
        EXPECT_NE(what.find("line 2"), std::string::npos) << what;
        EXPECT_NE(what.find("0xE9"), std::string::npos) << what;
        EXPECT_EQ(e.offset(), 17 + 3) << what;  // "blorp …\n" is 17 bytes, then "caf"
    }
    // A word Festival cannot take (valid UTF-8, but not a plain name) names its line too.
    test::write_file(dir / "utf8.lex", "blorp b l ao r p\ncaf\xC3\xA9 K AE0 F EY1\n");
    try {
        align::read_lexicon(dir / "utf8.lex");
        FAIL() << "no error";
    } catch (const FormatError& e) {
        EXPECT_NE(std::string(e.what()).find("utf8.lex"), std::string::npos) << e.what();
        EXPECT_NE(std::string(e.what()).find("line 2"), std::string::npos) << e.what();
    }
    // Through the command: exit 1 with one line naming the file and line, not a usage error.
    test::write_file(dir / "take.wav", "");
    const auto r = test::run_command(bin() + " label " + (dir / "take.wav").string() + " --text 'the time' --lexicon " +
                                     (dir / "latin1.lex").string());
    EXPECT_EQ(r.exit_code, 1) << r.err;
    EXPECT_NE(r.err.find("latin1.lex"), std::string::npos) << r.err;
    EXPECT_NE(r.err.find("line 2"), std::string::npos) << r.err;
}

// An entry of 400,000 phones (a broken file, not a word) is refused with its line, at once;
// an entry of the longest size allowed is read.
TEST(Lexicon, AbsurdlyLongEntryIsRefused) {
    const fs::path dir = test::temp_dir("lex_long");
    auto entry = [](const std::string& word, size_t phones) {
        std::string line = word;
        for (size_t k = 0; k < phones; ++k) line += k % 2 ? " AH0" : " B";
        return line + "\n";
    };
    test::write_file(dir / "max.lex", entry("longest", align::kMaxLexiconPhones));
    EXPECT_EQ(align::read_lexicon(dir / "max.lex").at("longest").size(), align::kMaxLexiconPhones);
    test::write_file(dir / "huge.lex", "blorp b l ao r p\n" + entry("huge", 400000));
    try {
        align::read_lexicon(dir / "huge.lex");
        FAIL() << "no error";
    } catch (const FormatError& e) {
        EXPECT_NE(std::string(e.what()).find("line 2"), std::string::npos) << e.what();
        EXPECT_NE(std::string(e.what()).find("more than " + std::to_string(align::kMaxLexiconPhones) + " phones"),
                  std::string::npos)
            << e.what();
    }
}

// A prompt of 180,000 characters is not a take's prompt: labelling refuses it at once
// instead of aligning it for most of a minute.
TEST(Label, AbsurdlyLongPromptIsRefused) {
    std::string text;
    while (text.size() < 180000) text += "the time is now ten past four. ";
    Audio a;
    a.samples.assign(16000, 0.f);
    try {
        align::label(a, text);
        FAIL() << "no error";
    } catch (const UsageError& e) {
        EXPECT_NE(std::string(e.what()).find(std::to_string(tts::kMaxPromptChars)), std::string::npos) << e.what();
    }
}

TEST(Label, FestivalSpeechLabelsMatchTruth) {
    tts::SpeakOptions o;
    o.duration_stretch = 1.15;
    const tts::Utterance truth = tts::speak(kPrompt, o);
    Audio a = truth.audio;
    const double lead = 0.25;
    a.samples.insert(a.samples.begin(), static_cast<size_t>(lead * a.sample_rate), 0.f);
    const align::Alignment al = align::label(a, kPrompt);
    EXPECT_FALSE(al.flagged) << al.reason;
    EXPECT_TRUE(al.reason.empty());
    ASSERT_EQ(labels(al.phones), labels(truth.phones));
    EXPECT_EQ(labels(al.words), labels(truth.words));
    int within = 0;
    for (size_t i = 0; i + 1 < al.phones.size(); ++i)
        within += std::abs(al.phones[i].end_s - (truth.phones[i].end_s + lead)) <= 0.020;
    EXPECT_GE(within, 0.8 * static_cast<double>(al.phones.size() - 1));
    EXPECT_DOUBLE_EQ(al.phones.front().start_s, 0.0);
    EXPECT_NEAR(al.phones.back().end_s, a.duration_s(), 1e-9);
    for (size_t i = 1; i < al.phones.size(); ++i) EXPECT_DOUBLE_EQ(al.phones[i].start_s, al.phones[i - 1].end_s);
    for (size_t i = 0; i < al.words.size(); ++i)
        EXPECT_NEAR(al.words[i].start_s, truth.words[i].start_s + lead, 0.040) << al.words[i].label;
}

TEST(Label, WrongSentenceSilenceAndEmptyAreFlagged) {
    const Audio a = spoken(kPrompt);
    const auto wrong = align::label(a, "the time is now almost twelve in the morning");
    EXPECT_TRUE(wrong.flagged);
    EXPECT_NE(wrong.reason.find("does not match"), std::string::npos) << wrong.reason;
    // A misread: one word changed.
    const auto misread = align::label(a, "the time is now ten past five p.m.");
    EXPECT_TRUE(misread.flagged) << misread.score << " " << misread.worst_word_score;

    Audio silence;
    silence.samples.assign(2 * 16000, 0.f);
    const auto s = align::label(silence, kPrompt);
    EXPECT_TRUE(s.flagged);
    EXPECT_NE(s.reason.find("silent"), std::string::npos) << s.reason;
    EXPECT_TRUE(s.phones.empty());

    const auto e = align::label(Audio{}, kPrompt);
    EXPECT_TRUE(e.flagged);
    EXPECT_NE(e.reason.find("empty"), std::string::npos) << e.reason;
}

TEST(Label, UnknownWordIsNamedAndTheLexiconOptionGivesIt) {
    const std::string text = "the time is now zyzzlex past four";
    try {
        align::label(spoken(kPrompt), text);
        FAIL() << "no error";
    } catch (const align::UnknownWordError& e) {
        EXPECT_EQ(e.word(), "zyzzlex");
        EXPECT_NE(std::string(e.what()).find("--lexicon"), std::string::npos) << e.what();
    }
    align::LabelOptions o;
    o.lexicon["zyzzlex"] = {"z", "ih", "z", "l", "eh", "k", "s"};
    // Festival speaks the word with the given pronunciation; the take of it aligns unflagged.
    tts::SpeakOptions so;
    so.pronunciations = o.lexicon;
    Audio a = tts::speak(text, so).audio;
    const auto al = align::label(a, text, o);
    EXPECT_FALSE(al.flagged) << al.reason;
    const auto words = labels(al.words);
    EXPECT_NE(std::find(words.begin(), words.end(), "zyzzlex"), words.end());
    EXPECT_THROW(align::label(a, "   "), UsageError);
    align::LabelOptions bad;
    bad.voice = "no such voice";
    EXPECT_THROW(align::label(a, text, bad), UsageError);
    bad.voice = "nosuchvoice";
    EXPECT_THROW(align::label(a, text, bad), Error);
}

TEST(LabelCli, WritesTextGridAndLabelJson) {
    if (!fs::exists(bin())) GTEST_SKIP() << "mofrag binary not built: " << bin();
    const fs::path dir = test::temp_dir("label_cli");
    replay::write_wav(dir / "take.wav", spoken(kPrompt));
    auto r = test::run_command(bin() + " label " + (dir / "take.wav").string() + " --text '" + kPrompt + "' --json");
    ASSERT_EQ(r.exit_code, 0) << r.err;
    const auto j = nlohmann::json::parse(r.out);
    EXPECT_EQ(j["flagged"], false);
    EXPECT_EQ(j["reason"], "");
    EXPECT_EQ(j["text"], kPrompt);
    const auto grid = replay::read_textgrid(dir / "take.TextGrid");
    ASSERT_TRUE(grid.tier("phones"));
    ASSERT_TRUE(grid.tier("words"));
    const auto words = replay::labelled_segments(*grid.tier("words"));
    EXPECT_EQ(words.size(), j["words"].size());
    EXPECT_EQ(words.front().label, "the");
    const auto file = nlohmann::json::parse(test::read_file(dir / "take.label.json"));
    for (const char* k : {"text", "score", "flagged", "reason", "words", "phones"}) EXPECT_TRUE(file.contains(k)) << k;

    // --out names the TextGrid; the label JSON goes beside it.
    r = test::run_command(bin() + " label " + (dir / "take.wav").string() + " --text '" + kPrompt + "' --out " +
                          (dir / "other.TextGrid").string());
    EXPECT_EQ(r.exit_code, 0) << r.err;
    EXPECT_TRUE(fs::exists(dir / "other.TextGrid"));
    EXPECT_TRUE(fs::exists(dir / "other.label.json"));
}

TEST(LabelCli, BadRecordingsAndPrompts) {
    if (!fs::exists(bin())) GTEST_SKIP() << "mofrag binary not built: " << bin();
    const fs::path dir = test::temp_dir("label_bad");
    auto run = [&](const std::string& args) { return test::run_command(bin() + " label " + args); };
    auto one_line = [](const std::string& err) {
        return err.rfind("mofrag: ", 0) == 0 && err.find('\n') == err.size() - 1;
    };

    // A WAV with a header and no samples: flagged, with the label file saying why.
    replay::write_wav(dir / "empty.wav", Audio{});
    auto r = run((dir / "empty.wav").string() + " --text '" + kPrompt + "' --json");
    ASSERT_EQ(r.exit_code, 0) << r.err;
    auto j = nlohmann::json::parse(r.out);
    EXPECT_EQ(j["flagged"], true);
    EXPECT_NE(j["reason"].get<std::string>().find("empty"), std::string::npos);
    EXPECT_FALSE(fs::exists(dir / "empty.TextGrid"));
    EXPECT_TRUE(fs::exists(dir / "empty.label.json"));

    // A file of no bytes, a truncated WAV, and bytes that are no audio: one line, exit 1.
    test::write_file(dir / "zero.wav", "");
    r = run((dir / "zero.wav").string() + " --text '" + kPrompt + "'");
    EXPECT_EQ(r.exit_code, 1);
    EXPECT_TRUE(one_line(r.err)) << r.err;
    replay::write_wav(dir / "full.wav", spoken(kPrompt));
    const std::string bytes = test::read_file(dir / "full.wav");
    test::write_file(dir / "cut.wav", bytes.substr(0, 30));
    r = run((dir / "cut.wav").string() + " --text '" + kPrompt + "'");
    EXPECT_EQ(r.exit_code, 1);
    EXPECT_TRUE(one_line(r.err)) << r.err;
    test::write_file(dir / "noise.wav", std::string(5000, '\x5a'));
    r = run((dir / "noise.wav").string() + " --text '" + kPrompt + "'");
    EXPECT_EQ(r.exit_code, 1);
    EXPECT_TRUE(one_line(r.err)) << r.err;
    // Cut mid-data: what is there is labelled, and the take is flagged or aligned, never a crash.
    test::write_file(dir / "half.wav", bytes.substr(0, bytes.size() / 2));
    r = run((dir / "half.wav").string() + " --text '" + kPrompt + "' --json");
    EXPECT_TRUE(r.exit_code == 0 || (r.exit_code == 1 && one_line(r.err))) << r.err;
    if (r.exit_code == 0) {
        EXPECT_EQ(nlohmann::json::parse(r.out)["flagged"], true) << r.out;
    }

    // Silence.
    Audio quiet;
    quiet.samples.assign(3 * 16000, 0.f);
    replay::write_wav(dir / "quiet.wav", quiet);
    r = run((dir / "quiet.wav").string() + " --text '" + kPrompt + "' --json");
    ASSERT_EQ(r.exit_code, 0) << r.err;
    EXPECT_EQ(nlohmann::json::parse(r.out)["flagged"], true);

    // Unknown word: named, exit 1; with --lexicon it aligns.
    r = run((dir / "full.wav").string() + " --text 'the time is now zyzzlex past four'");
    EXPECT_EQ(r.exit_code, 1);
    EXPECT_TRUE(one_line(r.err)) << r.err;
    EXPECT_NE(r.err.find("\"zyzzlex\""), std::string::npos) << r.err;
    test::write_file(dir / "extra.lex", "zyzzlex Z IH1 Z L EH0 K S\n");
    r = run((dir / "full.wav").string() + " --text 'the time is now zyzzlex past four' --lexicon " +
            (dir / "extra.lex").string() + " --json");
    EXPECT_EQ(r.exit_code, 0) << r.err;
    EXPECT_EQ(nlohmann::json::parse(r.out)["flagged"], true);  // the take says "ten", not "zyzzlex"

    // Missing or empty text, unknown voice: usage errors.
    r = run((dir / "full.wav").string());
    EXPECT_EQ(r.exit_code, 2);
    r = run((dir / "full.wav").string() + " --text ''");
    EXPECT_EQ(r.exit_code, 2);
    EXPECT_TRUE(one_line(r.err)) << r.err;
    r = run((dir / "full.wav").string() + " --text 'the time' --voice nosuchvoice");
    EXPECT_EQ(r.exit_code, 1);
    EXPECT_TRUE(one_line(r.err)) << r.err;
    EXPECT_NE(r.err.find("nosuchvoice"), std::string::npos) << r.err;
}

TEST(LabelCli, StrictStopsOnAFlaggedTakeAndTheAlignerIsAnOption) {
    if (!fs::exists(bin())) GTEST_SKIP() << "mofrag binary not built: " << bin();
    const fs::path dir = test::temp_dir("label_strict");
    const std::string take = (dir / "take.wav").string();
    replay::write_wav(take, spoken(kPrompt));
    const std::string wrong = " --text 'the time is now almost twelve in the morning'";
    auto one_line = [](const std::string& err) {
        return err.rfind("mofrag: ", 0) == 0 && err.find('\n') == err.size() - 1;
    };

    // Flagged without --strict: a result, exit 0.
    auto r = test::run_command(bin() + " label " + take + wrong + " --json");
    ASSERT_EQ(r.exit_code, 0) << r.err;
    EXPECT_EQ(nlohmann::json::parse(r.out)["flagged"], true);
    // With --strict: the labels are written, then one line and exit 1.
    fs::remove(dir / "take.label.json");
    r = test::run_command(bin() + " label " + take + wrong + " --strict");
    EXPECT_EQ(r.exit_code, 1) << r.out << r.err;
    EXPECT_TRUE(one_line(r.err)) << r.err;
    EXPECT_NE(r.err.find("flagged"), std::string::npos) << r.err;
    EXPECT_NE(r.err.find("does not match"), std::string::npos) << r.err;
    EXPECT_TRUE(fs::exists(dir / "take.label.json"));
    // A take that matches its prompt passes --strict.
    r = test::run_command(bin() + " label " + take + " --text '" + kPrompt + "' --strict --json");
    ASSERT_EQ(r.exit_code, 0) << r.err;
    auto j = nlohmann::json::parse(r.out);
    EXPECT_EQ(j["flagged"], false);
    // Festival's own voice: the warp onto its rendering gives the phones.
    EXPECT_EQ(j["aligner"], "synth");
    EXPECT_LT(j["dtw_cost"].get<double>(), 3.2);
    // A real speaker (CMU ARCTIC slt): the acoustic model gives them.
    const fs::path real = fs::path(MOFRAG_REAL_SPEECH_DIR) / "slt_arctic_a0009";
    fs::copy_file(real.string() + ".wav", dir / "real.wav");
    r = test::run_command(bin() + " label " + (dir / "real.wav").string() + " --text '" +
                          test::read_file(real.string() + ".txt").substr(0, test::read_file(real.string() + ".txt").find('\n')) +
                          "' --strict --json");
    ASSERT_EQ(r.exit_code, 0) << r.err;
    j = nlohmann::json::parse(r.out);
    EXPECT_EQ(j["aligner"], "hmm");
    EXPECT_GT(j["dtw_cost"].get<double>(), 3.2);

    // --aligner synth: alignment by synthesis; an unknown aligner is a usage error.
    r = test::run_command(bin() + " label " + take + " --text '" + kPrompt + "' --aligner synth --json");
    ASSERT_EQ(r.exit_code, 0) << r.err;
    j = nlohmann::json::parse(r.out);
    EXPECT_EQ(j["aligner"], "synth");
    EXPECT_GT(j["dtw_cost"].get<double>(), 0);
    r = test::run_command(bin() + " label " + take + " --text '" + kPrompt + "' --aligner dtw");
    EXPECT_EQ(r.exit_code, 2);
    EXPECT_TRUE(one_line(r.err)) << r.err;
}
