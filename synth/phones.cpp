#include "synth/phones.h"

#include <algorithm>
#include <array>
#include <cctype>

namespace mofrag::synth {

std::string normalise_phone(std::string_view label) {
    std::string s;
    s.reserve(label.size());
    for (char c : label) {
        if (std::isspace(static_cast<unsigned char>(c))) continue;
        if (std::isdigit(static_cast<unsigned char>(c))) continue;  // ARPAbet stress marks
        s.push_back(static_cast<char>(std::tolower(static_cast<unsigned char>(c))));
    }
    if (s.empty() || s == "sil" || s == "sp" || s == "h#" || s == "#" || s == "<sil>" || s == "sil>" ||
        s == "silence" || s == "pau")
        return "pau";
    return s;
}

bool is_silence(std::string_view phone) { return phone == "pau"; }

bool is_syllable_nucleus(std::string_view p) {
    static constexpr std::array<std::string_view, 21> kNuclei{
        "aa", "ae", "ah", "ao", "aw", "ax", "axr", "ay", "eh", "er", "ey",
        "ih", "ix", "iy", "ow", "oy", "uh", "uw", "el", "em", "en"};
    return std::find(kNuclei.begin(), kNuclei.end(), p) != kNuclei.end();
}

int viseme_class(std::string_view p) {
    struct Entry {
        std::string_view phone;
        int cls;
    };
    // Classes follow the usual lip-reading groups: lips closed, lower lip to teeth, tongue
    // between teeth, alveolar, post-alveolar (protruded), back consonants, rounded vowels and
    // glides, spread vowels, open vowels, silence.
    static constexpr std::array<Entry, 45> kTable{{
        {"p", 0},   {"b", 0},   {"m", 0},   {"em", 0},  {"f", 1},   {"v", 1},   {"th", 2},
        {"dh", 2},  {"t", 3},   {"d", 3},   {"n", 3},   {"s", 3},   {"z", 3},   {"l", 3},
        {"el", 3},  {"en", 3},  {"dx", 3},  {"nx", 3},  {"sh", 4},  {"zh", 4},  {"ch", 4},
        {"jh", 4},  {"k", 5},   {"g", 5},   {"ng", 5},  {"hh", 5},  {"w", 6},   {"uw", 6},
        {"uh", 6},  {"ow", 6},  {"oy", 6},  {"r", 6},   {"er", 6},  {"axr", 6}, {"ao", 6},
        {"iy", 7},  {"ih", 7},  {"ey", 7},  {"eh", 7},  {"y", 7},   {"ae", 7},  {"aa", 8},
        {"ah", 8},  {"ax", 8},  {"pau", 9},
    }};
    for (const auto& e : kTable)
        if (e.phone == p) return e.cls;
    if (p == "ay" || p == "aw" || p == "ix") return 8;
    return -1;
}

std::vector<PhoneSegment> tile_phones(const std::vector<PhoneSegment>& phones, double duration_s) {
    std::vector<PhoneSegment> sorted;
    for (const auto& p : phones)
        if (p.end_s > p.start_s) sorted.push_back({normalise_phone(p.label), p.start_s, p.end_s});
    std::stable_sort(sorted.begin(), sorted.end(),
                     [](const PhoneSegment& a, const PhoneSegment& b) { return a.start_s < b.start_s; });
    std::vector<PhoneSegment> out;
    auto push = [&out](PhoneSegment s) {
        if (s.end_s <= s.start_s) return;
        if (!out.empty() && is_silence(s.label) && is_silence(out.back().label) &&
            s.start_s <= out.back().end_s + 1e-9) {
            out.back().end_s = std::max(out.back().end_s, s.end_s);
            return;
        }
        out.push_back(std::move(s));
    };
    double t = 0;
    for (auto& p : sorted) {
        if (p.start_s > t + 1e-6) push({"pau", t, p.start_s});
        p.start_s = std::max(p.start_s, t);  // overlapping labels: the later one starts late
        if (p.end_s > p.start_s) {
            t = p.end_s;
            push(p);
        }
    }
    if (duration_s > t + 1e-6) push({"pau", t, duration_s});
    return out;
}

}  // namespace mofrag::synth
