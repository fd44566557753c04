#include "synth/prompt_suggest.h"

#include <algorithm>
#include <map>
#include <cctype>
#include <tuple>

#include "core/error.h"
#include "synth/phones.h"
#include "tts/festival.h"

namespace mofrag::synth {

namespace {

std::string lower(std::string s) {
    for (auto& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
    return s;
}

void add_phone_units(const std::vector<std::string>& labels, UnitSets& u) {
    // The same tiling the database applies: normalised, empty labels dropped, pauses merged.
    std::vector<std::string> p;
    for (const auto& l : labels) {
        auto n = normalise_phone(l);
        if (n.empty()) continue;
        if (!p.empty() && is_silence(n) && is_silence(p.back())) continue;
        p.push_back(std::move(n));
    }
    for (size_t j = 0; j < p.size(); ++j) {
        if (j + 1 < p.size()) u.diphones.insert(p[j] + "-" + p[j + 1]);
        if (is_syllable_nucleus(p[j]))
            u.contexts.insert((j > 0 ? p[j - 1] : "pau") + "-" + p[j] + "+" + (j + 1 < p.size() ? p[j + 1] : "pau"));
    }
}

template <typename Set>
std::vector<std::string> missing_from(const Set& have, const std::set<std::string>& covered) {
    std::vector<std::string> out;
    for (const auto& x : have)
        if (!covered.count(x)) out.push_back(x);
    return out;
}

}  // namespace

std::vector<std::string> running_text_sentences(const std::vector<std::string>& lines) {
    std::vector<std::string> out;
    std::string cur;
    auto flush = [&] {
        while (!cur.empty() && cur.back() == ' ') cur.pop_back();
        bool letter = false;
        for (char c : cur) letter |= std::isalpha(static_cast<unsigned char>(c)) != 0;
        if (letter) out.push_back(cur);
        cur.clear();
    };
    for (const auto& line : lines) {
        if (line.find_first_not_of(" \t\r") == std::string::npos) {
            flush();
            continue;
        }
        for (size_t i = 0; i < line.size(); ++i) {
            const char c = line[i];
            if (c == ' ' || c == '\t' || c == '\r') {
                if (!cur.empty() && cur.back() != ' ') cur += ' ';
                continue;
            }
            cur += c;
            if (c == '.' || c == '!' || c == '?' || c == ';' || c == ':') {
                while (i + 1 < line.size() && (line[i + 1] == '\'' || line[i + 1] == '"' || line[i + 1] == ')')) cur += line[++i];
                flush();
            }
        }
        if (!cur.empty() && cur.back() != ' ') cur += ' ';
    }
    flush();
    return out;
}

TextCoverage text_coverage(const UnitSets& corpus, const std::vector<PromptCandidate>& text) {
    TextCoverage c;
    std::map<std::string, int> count;
    for (const auto& sentence : text) {
        ++c.sentences;
        std::vector<std::string> p;
        for (const auto& l : sentence.phones) {
            auto n = normalise_phone(l);
            if (n.empty() || (!p.empty() && is_silence(n) && is_silence(p.back()))) continue;
            p.push_back(std::move(n));
        }
        for (size_t j = 0; j + 1 < p.size(); ++j) ++count[p[j] + "-" + p[j + 1]];
    }
    for (const auto& [d, n] : count) {
        const bool have = corpus.diphones.count(d) > 0;
        ++c.diphone_types;
        c.diphone_tokens += n;
        if (have) ++c.covered_types, c.covered_tokens += n;
        else c.missing.emplace_back(d, n);
    }
    std::stable_sort(c.missing.begin(), c.missing.end(), [](const auto& a, const auto& b) { return a.second > b.second; });
    return c;
}

UnitSets corpus_units(const UnitDatabase& db) {
    UnitSets u;
    for (const auto& t : db.takes()) {
        std::vector<std::string> labels;
        for (const auto& p : t.phones) labels.push_back(p.label);
        add_phone_units(labels, u);
        for (const auto& w : t.words)
            if (!w.label.empty()) u.words.insert(lower(w.label));
    }
    return u;
}

UnitSets sentence_units(const std::vector<std::string>& phones, const std::vector<std::string>& words) {
    UnitSets u;
    add_phone_units(phones, u);
    for (const auto& w : words)
        if (!w.empty()) u.words.insert(lower(w));
    return u;
}

std::vector<PromptCandidate> prompt_candidates(const std::vector<std::string>& texts,
                                               const std::vector<std::string>& spoken, const std::string& where,
                                               Progress* progress) {
    MOFRAG_ASSERT(spoken.empty() || spoken.size() == texts.size());
    std::vector<PromptCandidate> out;
    out.reserve(texts.size());
    tts::SpeakOptions so;
    so.audio = false;
    for (size_t i = 0; i < texts.size(); ++i) {
        const std::string& say = spoken.empty() ? texts[i] : spoken[i];
        const std::string name = where + " " + std::to_string(i + 1) + " \"" + texts[i] + "\"";
        tts::Utterance u;
        try {
            u = tts::speak(say, so);
        } catch (const std::exception& e) {
            throw Error(name + ": Festival cannot speak it: " + e.what());
        }
        PromptCandidate c;
        c.text = texts[i];
        bool spoken_phone = false;
        for (const auto& p : u.phones) {
            c.phones.push_back(p.label);
            spoken_phone |= !is_silence(normalise_phone(p.label));
        }
        for (const auto& w : u.words) c.words.push_back(w.label);
        if (!spoken_phone) throw Error(name + ": Festival finds nothing to speak in it");
        out.push_back(std::move(c));
        if (progress) progress->update(static_cast<std::int64_t>(i + 1));
    }
    return out;
}

SuggestReport suggest_prompts(const UnitDatabase& db, const std::vector<PromptCandidate>& candidates, int count) {
    SuggestReport r;
    r.candidates = static_cast<int>(candidates.size());
    UnitSets covered = corpus_units(db);
    r.diphones_before = static_cast<int>(covered.diphones.size());
    r.words_before = static_cast<int>(covered.words.size());
    r.contexts_before = static_cast<int>(covered.contexts.size());
    std::vector<UnitSets> units;
    units.reserve(candidates.size());
    std::set<std::string> reachable = covered.diphones;
    for (const auto& c : candidates) {
        units.push_back(sentence_units(c.phones, c.words));
        reachable.insert(units.back().diphones.begin(), units.back().diphones.end());
    }
    r.diphones_reachable = static_cast<int>(reachable.size());
    std::set<std::string> picked_texts;
    const int limit = count > 0 ? count : r.candidates;
    while (static_cast<int>(r.picks.size()) < limit) {
        int best = -1;
        std::tuple<size_t, size_t, size_t> best_gain{0, 0, 0};
        for (size_t i = 0; i < candidates.size(); ++i) {
            if (picked_texts.count(candidates[i].text)) continue;
            const auto& u = units[i];
            std::tuple<size_t, size_t, size_t> gain{missing_from(u.diphones, covered.diphones).size(),
                                                    missing_from(u.words, covered.words).size(),
                                                    missing_from(u.contexts, covered.contexts).size()};
            if (gain > best_gain) best_gain = gain, best = static_cast<int>(i);
        }
        if (best < 0) break;  // nothing adds a unit
        const auto& u = units[static_cast<size_t>(best)];
        SuggestedPrompt p;
        p.candidate = best;
        p.text = candidates[static_cast<size_t>(best)].text;
        p.new_diphones = missing_from(u.diphones, covered.diphones);
        p.new_words = missing_from(u.words, covered.words);
        p.new_contexts = missing_from(u.contexts, covered.contexts);
        covered.diphones.insert(u.diphones.begin(), u.diphones.end());
        covered.words.insert(u.words.begin(), u.words.end());
        covered.contexts.insert(u.contexts.begin(), u.contexts.end());
        p.diphones_after = static_cast<int>(covered.diphones.size());
        p.words_after = static_cast<int>(covered.words.size());
        p.contexts_after = static_cast<int>(covered.contexts.size());
        picked_texts.insert(p.text);
        r.picks.push_back(std::move(p));
    }
    r.diphones_after = static_cast<int>(covered.diphones.size());
    r.words_after = static_cast<int>(covered.words.size());
    r.contexts_after = static_cast<int>(covered.contexts.size());
    r.missing_after = missing_from(reachable, covered.diphones);
    return r;
}

}  // namespace mofrag::synth
