// Text for Festival: UTF-8 checked, accented Latin letters folded, the rest reported, long
// texts cut into pieces.
#include <gtest/gtest.h>

#include <sstream>

#include "core/error.h"
#include "tts/text.h"

using namespace mofrag;

namespace {

int word_count(const std::string& s) {
    std::istringstream in(s);
    std::string w;
    int n = 0;
    while (in >> w) ++n;
    return n;
}

}  // namespace

TEST(SpeakableText, Utf8Validity) {
    EXPECT_FALSE(tts::invalid_utf8_offset("plain ascii"));
    EXPECT_FALSE(tts::invalid_utf8_offset("caf\xC3\xA9 \xE2\x80\x99 \xF0\x9F\x98\x80"));  // é ’ 😀
    EXPECT_EQ(tts::invalid_utf8_offset("ab\xC3"), 2u);                 // truncated sequence
    EXPECT_EQ(tts::invalid_utf8_offset("a\xFF" "b"), 1u);              // never a lead byte
    EXPECT_EQ(tts::invalid_utf8_offset("\xC0\xAF"), 0u);               // overlong '/'
    EXPECT_EQ(tts::invalid_utf8_offset("x\xED\xA0\x80"), 1u);          // UTF-16 surrogate
    EXPECT_EQ(tts::invalid_utf8_offset("\xF4\x90\x80\x80"), 0u);       // above U+10FFFF
    EXPECT_EQ(tts::invalid_utf8_offset("ok \xC3\xA9\x80"), 5u);        // stray continuation byte
    try {
        tts::speakable_text("caf\xE9 au lait");  // Latin-1, not UTF-8
        FAIL() << "expected a usage error";
    } catch (const UsageError& e) {
        EXPECT_NE(std::string(e.what()).find("byte 3"), std::string::npos) << e.what();
        EXPECT_NE(std::string(e.what()).find("0xE9"), std::string::npos) << e.what();
    }
}

TEST(SpeakableText, AccentedLettersFoldWithAWarningPerWord) {
    const auto t = tts::speakable_text("caf\xC3\xA9 na\xC3\xAFve r\xC3\xA9sum\xC3\xA9 at noon");
    EXPECT_EQ(t.ascii, "cafe naive resume at noon");
    ASSERT_EQ(t.warnings.size(), 3u);
    EXPECT_NE(t.warnings[0].find("\"caf\xC3\xA9\""), std::string::npos) << t.warnings[0];
    EXPECT_NE(t.warnings[0].find("\"cafe\""), std::string::npos) << t.warnings[0];
    // Letters without a decomposition, capitals, Latin Extended-A.
    EXPECT_EQ(tts::speakable_text("Stra\xC3\x9F" "e \xC5\x92uvre \xC3\x86sir \xC5\x81\xC3\xB3" "d\xC5\xBA").ascii,
              "Strasse OEuvre AEsir Lodz");
    EXPECT_EQ(tts::speakable_text("\xC3\x80 \xC3\xBF \xC5\xBE").ascii, "A y z");
}

TEST(SpeakableText, PunctuationFoldsSilentlyAndTheRestIsReported) {
    const auto p = tts::speakable_text("don\xE2\x80\x99t \xE2\x80\x9Cstop\xE2\x80\x9D\xE2\x80\xA6");
    EXPECT_EQ(p.ascii, "don't \"stop\"...");
    EXPECT_TRUE(p.warnings.empty());
    const auto d = tts::speakable_text("say \xE6\x97\xA5\xE6\x9C\xAC now \xE2\x82\xAC" "5");  // 日本, €5
    EXPECT_EQ(d.ascii, "say  now 5");
    ASSERT_EQ(d.warnings.size(), 2u);
    EXPECT_NE(d.warnings[0].find("\xE6\x97\xA5\xE6\x9C\xAC"), std::string::npos) << d.warnings[0];
    EXPECT_NE(d.warnings[0].find("left out"), std::string::npos) << d.warnings[0];
    EXPECT_NE(d.warnings[1].find("\"5\""), std::string::npos) << d.warnings[1];
    // Many changed words: a bounded list and a count.
    std::string many;
    for (int i = 0; i < 50; ++i) many += "caf\xC3\xA9 ";
    const auto m = tts::speakable_text(many);
    ASSERT_EQ(m.warnings.size(), 21u);
    EXPECT_NE(m.warnings.back().find("30 more"), std::string::npos) << m.warnings.back();
}

TEST(SpeechPieces, SentencesAndBoundedLengths) {
    const std::string text = "The time is one a.m. now. Is it? Yes! 5 past two, then three.";
    const auto p = tts::speech_pieces(text);
    ASSERT_EQ(p.size(), 4u);
    EXPECT_EQ(p[0], "The time is one a.m. now.");  // "a.m. now": no capital, no cut
    EXPECT_EQ(p[1], " Is it?");
    EXPECT_EQ(p[2], " Yes!");
    EXPECT_EQ(p[3], " 5 past two, then three.");
    // 250 words without a full stop: pieces at most kMaxSpeechPieceWords words, cut after
    // commas where there are commas, and together the text again.
    std::string run;
    for (int i = 0; i < 250; ++i) run += (i % 25 == 24) ? "word, " : "word ";
    std::string joined;
    const auto q = tts::speech_pieces(run);
    EXPECT_GE(q.size(), 250u / tts::kMaxSpeechPieceWords);
    for (const auto& s : q) {
        EXPECT_LE(word_count(s), tts::kMaxSpeechPieceWords) << s;
        if (&s != &q.back()) {
            EXPECT_EQ(s.back(), ',') << s;
        }
        joined += s;
    }
    EXPECT_EQ(joined, run);
    std::string bare;
    for (int i = 0; i < 130; ++i) bare += "word ";
    const auto r = tts::speech_pieces(bare);
    ASSERT_EQ(r.size(), 3u);
    EXPECT_EQ(word_count(r[0]), tts::kMaxSpeechPieceWords);
    EXPECT_EQ(word_count(r[2]), 130 - 2 * tts::kMaxSpeechPieceWords);
    // Pieces without letters join a neighbour.
    const auto s = tts::speech_pieces("!!! Hello there. ... Bye.");
    for (const auto& x : s) EXPECT_NE(x.find_first_of("HelloBye"), std::string::npos) << x;
}
