#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <future>
#include <set>

#include "core/error.h"
#include "tts/festival.h"

using namespace mofrag;

namespace {

std::vector<std::string> labels(const std::vector<Segment>& s) {
    std::vector<std::string> out;
    for (const auto& x : s) out.push_back(x.label);
    return out;
}

tts::SpeakOptions audio_option(bool audio) {
    tts::SpeakOptions o;
    o.audio = audio;
    return o;
}

double rms(const std::vector<float>& x) {
    double sum = 0;
    for (float v : x) sum += static_cast<double>(v) * v;
    return x.empty() ? 0 : std::sqrt(sum / static_cast<double>(x.size()));
}

}  // namespace

TEST(Festival, KnownSentenceWords) {
    const auto u = tts::speak("the time is now five past one");
    EXPECT_EQ(labels(u.words),
              (std::vector<std::string>{"the", "time", "is", "now", "five", "past", "one"}));
    ASSERT_GE(u.phones.size(), 3u);
    EXPECT_EQ(u.phones.front().label, "pau");
    EXPECT_EQ(u.phones.back().label, "pau");
    EXPECT_DOUBLE_EQ(u.phones.front().start_s, 0.0);
}

TEST(Festival, PhoneTimesTileTheAudio) {
    const auto u = tts::speak("the time is now five past one");
    for (size_t i = 0; i < u.phones.size(); ++i) {
        EXPECT_LT(u.phones[i].start_s, u.phones[i].end_s) << i;
        if (i > 0) {
            EXPECT_DOUBLE_EQ(u.phones[i].start_s, u.phones[i - 1].end_s) << i;
        }
    }
    EXPECT_EQ(u.audio.sample_rate, 16000);
    EXPECT_EQ(u.audio.channels, 1);
    EXPECT_NEAR(u.phones.back().end_s, u.audio.duration_s(), 0.010);
    EXPECT_NEAR(u.duration_s(), u.audio.duration_s(), 0.010);
    // Words sit inside the speech, in order, between the pauses.
    for (size_t i = 0; i < u.words.size(); ++i) {
        EXPECT_GE(u.words[i].start_s, u.phones.front().end_s - 1e-9);
        EXPECT_LE(u.words[i].end_s, u.phones.back().start_s + 1e-9);
        if (i > 0) {
            EXPECT_GE(u.words[i].start_s, u.words[i - 1].end_s - 1e-9);
        }
    }
}

TEST(Festival, TimingWithoutAudioMatchesFestivalSegmentsWithAudio) {
    tts::SpeakOptions no_audio;
    no_audio.audio = false;
    const auto a = tts::speak("the time is now five past one", no_audio);
    const auto b = tts::speak("the time is now five past one");
    EXPECT_TRUE(a.audio.samples.empty());
    ASSERT_EQ(labels(a.phones), labels(b.phones));
    for (size_t i = 0; i + 1 < a.phones.size(); ++i) EXPECT_DOUBLE_EQ(a.phones[i].end_s, b.phones[i].end_s);
}

TEST(Festival, AudioIsNotSilent) {
    const auto u = tts::speak("the time is now five past one");
    EXPECT_GT(rms(u.audio.samples), 0.01);
    for (float v : u.audio.samples) ASSERT_LE(std::abs(v), 1.0f);
}

TEST(Festival, DurationStretchLengthensSpeech) {
    tts::SpeakOptions slow;
    slow.duration_stretch = 1.5;
    const auto a = tts::speak("the time is now five past one");
    const auto b = tts::speak("the time is now five past one", slow);
    ASSERT_EQ(labels(a.phones), labels(b.phones));
    // Speech between the leading and trailing pauses.
    auto speech = [](const tts::Utterance& u) { return u.phones.back().start_s - u.phones.front().end_s; };
    EXPECT_NEAR(speech(b) / speech(a), 1.5, 0.1);
    EXPECT_GT(b.audio.duration_s(), 1.3 * a.audio.duration_s());
}

TEST(Festival, PhonesBelongToThePhoneSet) {
    const auto set = tts::phone_set();
    const std::set<std::string> names(set.begin(), set.end());
    EXPECT_TRUE(names.count("pau"));
    EXPECT_EQ(tts::silence_phone(), "pau");
    // The radio (ARPAbet-style) set used by kal_diphone.
    for (const char* p : {"aa", "ae", "ah", "ao", "aw", "ax", "ay", "b", "ch", "d", "dh", "eh", "er", "ey",
                          "f", "g", "hh", "ih", "iy", "jh", "k", "l", "m", "n", "ng", "ow", "oy", "p",
                          "r", "s", "sh", "t", "th", "uh", "uw", "v", "w", "y", "z", "zh"})
        EXPECT_TRUE(names.count(p)) << p;
    for (const auto& p : tts::speak("a quick brown fox jumps over the lazy dog", audio_option(false)).phones)
        EXPECT_TRUE(names.count(p.label)) << p.label;
}

TEST(Festival, LexiconPronunciation) {
    // CMU dictionary: ONE  W AH1 N; FIVE  F AY1 V.
    EXPECT_EQ(tts::phones_for("one"), (std::vector<std::string>{"pau", "w", "ah", "n", "pau"}));
    EXPECT_EQ(tts::phones_for("five"), (std::vector<std::string>{"pau", "f", "ay", "v", "pau"}));
}

TEST(Festival, NumbersAreExpanded) {
    const auto u = tts::speak("at 12 o'clock", audio_option(false));
    const auto w = labels(u.words);
    EXPECT_NE(std::find(w.begin(), w.end(), "twelve"), w.end());
}

TEST(Festival, UnknownWordsGoThroughLetterToSound) {
    const auto u = tts::speak("zorblaxify", audio_option(false));
    ASSERT_EQ(u.words.size(), 1u);
    EXPECT_GT(u.phones.size(), 4u);  // pau + several phones + pau
}

TEST(Festival, QuotesAndBackslashesAreText) {
    const auto u = tts::speak("say \"hello\" now", audio_option(false));
    EXPECT_EQ(labels(u.words), (std::vector<std::string>{"say", "hello", "now"}));
    EXPECT_NO_THROW(tts::speak("a \\ b \"", audio_option(false)));
}

TEST(Festival, ManyUtterancesSurviveGarbageCollection) {
    // Enough work to run SIOD's collector several times on the small heap.
    const std::string text =
        "the time is now a little after quarter to twelve in the afternoon, and 1234 people "
        "are waiting outside the station for the 5:45 train";
    const auto first = labels(tts::speak(text, audio_option(false)).phones);
    for (int i = 0; i < 30; ++i) ASSERT_EQ(labels(tts::speak(text, audio_option(i % 3 == 0)).phones), first) << i;
}

TEST(Festival, NonAsciiTextAsTheFirstUtterance) {
    // Under ctest every test runs in a fresh process, so this is the first call after start-up:
    // Festival's garbage collector runs early here and must see every live cell.
    const auto u = tts::speak("caf\xC3\xA9 na\xC3\xAFve r\xC3\xA9sum\xC3\xA9 the time is now one");
    EXPECT_GE(u.words.size(), 5u);
    EXPECT_NEAR(u.duration_s(), u.audio.duration_s(), 0.010);
}

TEST(Festival, AccentedLettersAreSpokenAsTheirBaseLetters) {
    // "café" was spoken as "caf": Festival drops bytes it does not know.
    const auto accented = tts::speak("caf\xC3\xA9 na\xC3\xAFve", audio_option(false));
    const auto plain = tts::speak("cafe naive", audio_option(false));
    EXPECT_EQ(labels(accented.phones), labels(plain.phones));
    EXPECT_EQ(labels(accented.words), labels(plain.words));
    EXPECT_EQ(accented.warnings.size(), 2u);
    EXPECT_EQ(accented.text, "caf\xC3\xA9 na\xC3\xAFve");
    EXPECT_TRUE(plain.warnings.empty());
}

TEST(Festival, InvalidUtf8IsAUsageError) {
    EXPECT_THROW(tts::speak("caf\xE9", audio_option(false)), UsageError);
    EXPECT_THROW(tts::speak("\xE6\x97\xA5\xE6\x9C\xAC", audio_option(false)), Error);  // nothing speakable
}

TEST(Festival, LongTextIsSpokenSentenceBySentence) {
    // Spoken in pieces, a text says the words of its sentences spoken one by one, in order,
    // with one pause where two sentences meet, and still tiles its audio.
    const std::vector<std::string> sentences{"The time is now one.", "It is almost two pm.", "Quarter past three."};
    std::string text;
    std::vector<std::string> words;
    for (const auto& s : sentences) {
        text += (text.empty() ? "" : " ") + s;
        for (const auto& w : labels(tts::speak(s, audio_option(false)).words)) words.push_back(w);
    }
    const auto u = tts::speak(text);
    EXPECT_EQ(labels(u.words), words);
    const std::string pau = tts::silence_phone();
    ASSERT_FALSE(u.phones.empty());
    EXPECT_EQ(u.phones.front().label, pau);
    EXPECT_EQ(u.phones.back().label, pau);
    EXPECT_EQ(u.phones.front().start_s, 0.0);
    for (size_t i = 1; i < u.phones.size(); ++i) {
        EXPECT_EQ(u.phones[i].start_s, u.phones[i - 1].end_s) << i;
        EXPECT_FALSE(u.phones[i].label == pau && u.phones[i - 1].label == pau) << i;
    }
    for (size_t i = 1; i < u.words.size(); ++i) EXPECT_GE(u.words[i].start_s, u.words[i - 1].end_s - 1e-9) << i;
    EXPECT_NEAR(u.duration_s(), u.audio.duration_s(), 1.0 / u.audio.sample_rate);
}

TEST(Festival, EmptyTextThrows) {
    EXPECT_THROW(tts::speak(""), Error);
    EXPECT_THROW(tts::speak("   \n\t"), Error);
    EXPECT_THROW(tts::speak("!!! ..."), Error);
    // Festival still works after a refusal.
    EXPECT_EQ(tts::phones_for("one").size(), 5u);
}

TEST(Festival, BadStretchIsAUsageError) {
    for (double stretch : {0.0, std::nan("")}) {
        tts::SpeakOptions o = audio_option(false);
        o.duration_stretch = stretch;
        EXPECT_THROW(tts::speak("one", o), UsageError);
    }
}

TEST(Festival, CallersOnSeveralThreadsAreSerialised) {
    auto job = [] { return tts::speak("the time is now one", audio_option(false)); };
    auto f1 = std::async(std::launch::async, job);
    auto f2 = std::async(std::launch::async, job);
    auto f3 = std::async(std::launch::async, job);
    const auto a = f1.get(), b = f2.get(), c = f3.get();
    EXPECT_EQ(labels(a.phones), labels(b.phones));
    EXPECT_EQ(labels(a.phones), labels(c.phones));
    EXPECT_EQ(a.phones.back().end_s, c.phones.back().end_s);
}

// A second voice (Debian's festvox-us-slt-hts): its own rate and timing, the HTS engine's
// durations in the phones (they must tile its audio), the stretch honoured through the engine's
// speed, and the default voice unchanged afterwards.
TEST(Festival, SecondVoiceHts) {
    const std::string text = "the time is now ten past four";
    const auto kal = tts::speak(text);
    tts::SpeakOptions o;
    o.voice = "cmu_us_slt_arctic_hts";
    const auto slt = tts::speak(text, o);
    EXPECT_EQ(slt.audio.sample_rate, 32000);
    EXPECT_EQ(labels(slt.words), labels(kal.words));
    EXPECT_NEAR(slt.phones.back().end_s, slt.audio.duration_s(), 1e-6);
    EXPECT_EQ(slt.phones.front().label, "pau");
    o.duration_stretch = 1.25;
    const auto slow = tts::speak(text, o);
    // Speech (without the pauses, which HTS does not scale the same way) lasts about 1.25 times as long.
    auto speech = [](const tts::Utterance& u) { return u.phones[u.phones.size() - 2].end_s - u.phones[0].end_s; };
    EXPECT_NEAR(speech(slow) / speech(slt), 1.25, 0.08);
    const auto again = tts::speak(text);
    EXPECT_EQ(again.audio.sample_rate, 16000);
    ASSERT_EQ(again.phones.size(), kal.phones.size());
    for (size_t i = 0; i < kal.phones.size(); ++i) EXPECT_DOUBLE_EQ(again.phones[i].end_s, kal.phones[i].end_s);
    EXPECT_EQ(again.audio.samples, kal.audio.samples);
    o.voice = "no_such_voice";
    try {
        tts::speak(text, o);
        FAIL() << "no error";
    } catch (const Error& e) {
        EXPECT_NE(std::string(e.what()).find("no_such_voice"), std::string::npos) << e.what();
    }
    EXPECT_EQ(tts::speak(text).phones.size(), kal.phones.size());
    o.voice = "bad voice";
    EXPECT_THROW(tts::speak(text, o), UsageError);
}
