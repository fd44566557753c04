#include "sim/grammar.h"

#include <algorithm>
#include <cstdio>
#include <map>
#include <random>
#include <sstream>

#include "core/error.h"
#include "tts/festival.h"

namespace mofrag::sim {

namespace {

const std::vector<std::string> kQualifiers = {"exactly", "just after", "a little after", "almost"};
const std::vector<std::string> kMinutes = {
    "",           "five past",       "ten past",       "quarter past", "twenty past", "twenty five past",
    "half past", "twenty five to", "twenty to",      "quarter to",   "ten to",      "five to"};
const std::vector<std::string> kHours = {"one", "two",  "three", "four",   "five",   "six",
                                         "seven", "eight", "nine", "ten", "eleven", "twelve"};
const std::vector<std::string> kDayParts = {"in the morning", "in the afternoon", "am", "pm"};

}  // namespace

std::vector<std::string> grammar_sentences() {
    std::vector<std::string> out;
    out.reserve(kQualifiers.size() * kMinutes.size() * kHours.size() * kDayParts.size());
    for (const auto& q : kQualifiers)
        for (const auto& m : kMinutes)
            for (const auto& h : kHours)
                for (const auto& d : kDayParts) {
                    std::string s = "the time is now " + q + " ";
                    if (!m.empty()) s += m + " ";
                    s += h + " " + d;
                    out.push_back(std::move(s));
                }
    return out;
}

std::vector<std::string> sentence_words(const std::string& sentence) {
    std::vector<std::string> words;
    std::istringstream in(sentence);
    for (std::string w; in >> w;) words.push_back(w);
    return words;
}

std::set<std::string> grammar_words() {
    std::set<std::string> words;
    for (const auto& s : grammar_sentences())
        for (auto& w : sentence_words(s)) words.insert(w);
    return words;
}

std::set<std::string> diphones_of(const std::vector<std::string>& phones) {
    std::set<std::string> out;
    const std::string* prev = nullptr;
    for (const auto& p : phones) {
        if (prev && !(*prev == "pau" && p == "pau")) out.insert(*prev + "-" + p);
        prev = &p;
    }
    return out;
}

const std::vector<std::vector<std::string>>& grammar_phones(const std::function<void(int, int)>& progress) {
    static const std::vector<std::vector<std::string>> phones = [&progress] {
        const auto all = grammar_sentences();
        std::vector<std::vector<std::string>> out;
        for (const auto& s : all) {
            try {
                out.push_back(tts::phones_for(spoken_text(s)));
            } catch (const Error& e) {
                throw Error("grammar sentence \"" + s + "\": " + e.what());
            }
            if (progress && (out.size() % 64 == 0 || out.size() == all.size()))
                progress(static_cast<int>(out.size()), static_cast<int>(all.size()));
        }
        return out;
    }();
    return phones;
}

std::set<std::string> grammar_diphones() {
    std::set<std::string> out;
    for (const auto& p : grammar_phones()) out.merge(diphones_of(p));
    return out;
}

namespace {

// The greedy cover of one seed: the grammar in shuffled order, the indices (into it) of the
// cover sentences in the order they were chosen, and how many of those cover the words.
struct Cover {
    std::vector<std::string> shuffled;
    std::vector<size_t> order;
    int word_cover = 0;
};

Cover greedy_cover(std::mt19937_64& rng) {
    const std::vector<std::string> all = grammar_sentences();
    const auto& phones = grammar_phones();
    std::vector<size_t> perm(all.size());
    for (size_t i = 0; i < perm.size(); ++i) perm[i] = i;
    // Fisher–Yates with our own index draw: std::shuffle's use of the engine is not
    // specified, and the corpus must be the same with every standard library.
    for (size_t i = perm.size() - 1; i > 0; --i) std::swap(perm[i], perm[static_cast<size_t>(rng() % (i + 1))]);

    // Words and diphones as small integers, per sentence (in shuffled order).
    std::map<std::string, int> word_id, diphone_id;
    std::vector<std::vector<int>> words(all.size()), diphones(all.size());
    Cover c;
    for (size_t i = 0; i < all.size(); ++i) {
        const size_t g = perm[i];
        c.shuffled.push_back(all[g]);
        std::set<std::string> ws;
        for (auto& w : sentence_words(all[g])) ws.insert(w);
        for (const auto& w : ws) words[i].push_back(word_id.emplace(w, static_cast<int>(word_id.size())).first->second);
        for (const auto& d : diphones_of(phones[g]))
            diphones[i].push_back(diphone_id.emplace(d, static_cast<int>(diphone_id.size())).first->second);
    }
    std::vector<char> word_seen(word_id.size(), 0), diphone_seen(diphone_id.size(), 0), taken(all.size(), 0);
    size_t words_left = word_id.size(), diphones_left = diphone_id.size();
    // Words first (new words dominate, new diphones break ties), then diphones; the first
    // sentence in shuffled order wins a tie, so the seed decides.
    const std::int64_t word_weight = 1 << 20;
    while (words_left > 0 || diphones_left > 0) {
        size_t best = all.size();
        std::int64_t best_gain = 0;
        for (size_t i = 0; i < all.size(); ++i) {
            if (taken[i]) continue;
            std::int64_t gain = 0;
            for (int w : words[i]) gain += word_seen[static_cast<size_t>(w)] ? 0 : word_weight;
            for (int d : diphones[i]) gain += diphone_seen[static_cast<size_t>(d)] ? 0 : 1;
            if (gain > best_gain) best_gain = gain, best = i;
        }
        if (best == all.size()) break;  // cannot happen: every item occurs in some sentence
        taken[best] = 1;
        c.order.push_back(best);
        for (int w : words[best])
            if (!word_seen[static_cast<size_t>(w)]) word_seen[static_cast<size_t>(w)] = 1, --words_left;
        for (int d : diphones[best])
            if (!diphone_seen[static_cast<size_t>(d)]) diphone_seen[static_cast<size_t>(d)] = 1, --diphones_left;
        if (words_left == 0 && c.word_cover == 0) c.word_cover = static_cast<int>(c.order.size());
    }
    return c;
}

std::mt19937_64 cover_rng(std::uint64_t seed) { return std::mt19937_64(seed ^ 0x7F4A7C159E3779B9ull); }

}  // namespace

CoverSize cover_size(std::uint64_t seed) {
    auto rng = cover_rng(seed);
    const Cover c = greedy_cover(rng);
    return {c.word_cover, static_cast<int>(c.order.size())};
}

std::vector<std::string> choose_sentences(int count, std::uint64_t seed) {
    const int total = static_cast<int>(grammar_sentences().size());
    if (count <= 0 || count > total)
        throw UsageError("sentence count must be in 1.." + std::to_string(total) + ", got " + std::to_string(count));
    auto rng = cover_rng(seed);
    const Cover c = greedy_cover(rng);
    if (count < c.word_cover)
        throw UsageError(std::to_string(count) + " sentences cannot cover every word of the grammar; use at least " +
                         std::to_string(c.word_cover));
    std::vector<std::string> out;
    std::vector<char> taken(c.shuffled.size(), 0);
    for (size_t k = 0; k < c.order.size() && static_cast<int>(out.size()) < count; ++k) {
        taken[c.order[k]] = 1;
        out.push_back(c.shuffled[c.order[k]]);
    }
    for (size_t i = 0; i < c.shuffled.size() && static_cast<int>(out.size()) < count; ++i)
        if (!taken[i]) taken[i] = 1, out.push_back(c.shuffled[i]);
    // Interleave the cover sentences with the rest, so any prefix is a varied sample.
    for (size_t i = out.size() - 1; i > 0; --i) std::swap(out[i], out[static_cast<size_t>(rng() % (i + 1))]);
    return out;
}

std::string spoken_text(const std::string& sentence) {
    std::string out;
    for (const auto& w : sentence_words(sentence)) {
        if (!out.empty()) out += ' ';
        if (w == "am") out += "a.m.";
        else if (w == "pm") out += "p.m.";
        else out += w;
    }
    return out;
}

std::string take_name(int index) {
    char buf[32];
    std::snprintf(buf, sizeof buf, "take_%03d", index + 1);
    return buf;
}

}  // namespace mofrag::sim
