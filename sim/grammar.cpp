#include "sim/grammar.h"

#include <algorithm>
#include <cstdio>
#include <random>
#include <sstream>

#include "core/error.h"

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

std::vector<std::string> choose_sentences(int count, std::uint64_t seed) {
    std::vector<std::string> all = grammar_sentences();
    if (count <= 0 || count > static_cast<int>(all.size()))
        throw UsageError("sentence count must be in 1.." + std::to_string(all.size()) + ", got " +
                         std::to_string(count));
    std::mt19937_64 rng(seed ^ 0x7F4A7C159E3779B9ull);
    // Fisher–Yates with our own index draw: std::shuffle's use of the engine is not
    // specified, and the corpus must be the same with every standard library.
    for (size_t i = all.size() - 1; i > 0; --i) std::swap(all[i], all[static_cast<size_t>(rng() % (i + 1))]);
    std::set<std::string> missing = grammar_words();
    std::vector<std::string> chosen;
    std::vector<bool> taken(all.size(), false);
    // Greedy cover: repeatedly take the (first, in shuffled order) sentence that adds the
    // most uncovered words.
    while (!missing.empty()) {
        size_t best = all.size();
        int best_gain = 0;
        for (size_t i = 0; i < all.size(); ++i) {
            if (taken[i]) continue;
            std::set<std::string> ws;
            for (auto& w : sentence_words(all[i])) ws.insert(w);
            int gain = 0;
            for (const auto& w : ws) gain += static_cast<int>(missing.count(w));
            if (gain > best_gain) best_gain = gain, best = i;
        }
        if (best == all.size()) break;
        taken[best] = true;
        chosen.push_back(all[best]);
        for (auto& w : sentence_words(all[best])) missing.erase(w);
    }
    if (static_cast<int>(chosen.size()) > count)
        throw UsageError(std::to_string(count) + " sentences cannot cover every word of the grammar; use at least " +
                         std::to_string(chosen.size()));
    for (size_t i = 0; i < all.size() && static_cast<int>(chosen.size()) < count; ++i)
        if (!taken[i]) taken[i] = true, chosen.push_back(all[i]);
    // Interleave the cover sentences with the rest, so any prefix is a varied sample.
    std::vector<std::string> out = chosen;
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
