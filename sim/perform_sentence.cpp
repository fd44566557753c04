// Speaking a sentence through Festival and performing it (the part of the actor that needs tts).
#include <algorithm>
#include <cctype>
#include <set>

#include "core/error.h"
#include "sim/actor.h"
#include "sim/grammar.h"
#include "sim/detail/perform.h"
#include "tts/festival.h"

namespace mofrag::sim {

namespace {

std::string letters(const std::string& s) {
    std::string out;
    for (char c : s)
        if (std::isalnum(static_cast<unsigned char>(c))) out += static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
    return out;
}

}  // namespace

std::vector<WordSegment> merge_words(const std::vector<WordSegment>& spoken, const std::vector<std::string>& written) {
    std::vector<WordSegment> out;
    size_t k = 0;
    for (const auto& w : written) {
        const std::string want = letters(w);
        if (k >= spoken.size()) return spoken;
        WordSegment seg = spoken[k];
        std::string have = letters(spoken[k].label);
        ++k;
        while (have.size() < want.size() && k < spoken.size() && want.starts_with(have)) {
            have += letters(spoken[k].label);
            seg.end_s = spoken[k].end_s;
            ++k;
        }
        if (have != want) return spoken;
        seg.label = w;
        out.push_back(seg);
    }
    if (k != spoken.size()) return spoken;
    return out;
}

std::string festival_text(const std::string& sentence) {
    static const std::set<std::string> grammar = [] {
        auto v = grammar_sentences();
        return std::set<std::string>(v.begin(), v.end());
    }();
    return grammar.count(sentence) ? spoken_text(sentence) : sentence;
}

SimTake perform_sentence(const FaceRig& rig, const std::string& sentence, const ActorStyle& style,
                         const ActorOptions& options) {
    tts::SpeakOptions so;
    so.duration_stretch = style.duration_stretch;
    tts::Utterance u;
    u = tts::speak(festival_text(sentence), so);  // its errors already say what and why
    if (u.phones.empty()) throw Error("Festival cannot speak \"" + sentence + "\": it gave no phones");
    for (const auto& p : u.phones)
        if (!phone_target(p.label))
            throw Error("Festival said phone '" + p.label + "' for \"" + sentence + "\", which has no articulation target");
    const std::vector<WordSegment> words = merge_words(u.words, sentence_words(sentence));
    return perform(rig, sentence, u.phones, words, u.audio, style, options);
}

}  // namespace mofrag::sim
