#include "align/phones.h"

#include <algorithm>
#include <cctype>
#include <sstream>

#include "core/error.h"

namespace mofrag::align {

const std::vector<PhoneMapping>& phone_table() {
    static const std::vector<PhoneMapping> table = {
        {"aa", "AA", ""},
        {"ae", "AE", ""},
        {"ah", "AH", "stressed AH (AH1, AH2)"},
        {"ax", "AH", "schwa: the CMU dictionary writes AH0"},
        {"ao", "AO", ""},
        {"aw", "AW", ""},
        {"axr", "ER", "unstressed r-coloured schwa: ER0"},
        {"ay", "AY", ""},
        {"b", "B", ""},
        {"ch", "CH", ""},
        {"d", "D", ""},
        {"dh", "DH", ""},
        {"dx", "D", "flap (Festival's post-lexical rule on t/d); the model has no flap"},
        {"eh", "EH", ""},
        {"el", "AH L", "syllabic l"},
        {"em", "AH M", "syllabic m"},
        {"en", "AH N", "syllabic n"},
        {"er", "ER", ""},
        {"ey", "EY", ""},
        {"f", "F", ""},
        {"g", "G", ""},
        {"hh", "HH", ""},
        {"hv", "HH", "voiced h"},
        {"ih", "IH", ""},
        {"iy", "IY", ""},
        {"jh", "JH", ""},
        {"k", "K", ""},
        {"l", "L", ""},
        {"m", "M", ""},
        {"n", "N", ""},
        {"nx", "N", "nasal flap"},
        {"ng", "NG", ""},
        {"ow", "OW", ""},
        {"oy", "OY", ""},
        {"p", "P", ""},
        {"r", "R", ""},
        {"s", "S", ""},
        {"sh", "SH", ""},
        {"t", "T", ""},
        {"th", "TH", ""},
        {"uh", "UH", ""},
        {"uw", "UW", ""},
        {"v", "V", ""},
        {"w", "W", ""},
        {"y", "Y", ""},
        {"z", "Z", ""},
        {"zh", "ZH", ""},
        {"pau", "SIL", "silence (dropped from word pronunciations)"},
        {"h#", "SIL", "silence"},
        {"brth", "SIL", "breath, as silence"},
    };
    return table;
}

namespace {
std::string lower(std::string s) {
    for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
    return s;
}
std::string upper(std::string s) {
    for (char& c : s) c = static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
    return s;
}
}  // namespace

std::vector<std::string> arpabet_of(const std::vector<std::string>& festival_phones) {
    std::vector<std::string> out;
    for (const auto& p : festival_phones) {
        const auto& t = phone_table();
        auto it = std::find_if(t.begin(), t.end(), [&](const PhoneMapping& m) { return p == m.festival; });
        if (it == t.end()) throw Error("phone \"" + p + "\" is not in Festival's radio phone set");
        std::istringstream in(it->arpabet);
        std::string a;
        while (in >> a)
            if (a != "SIL") out.push_back(a);
    }
    return out;
}

std::optional<std::string> festival_of(const std::string& phone) {
    std::string p = phone;
    char stress = 0;
    if (!p.empty() && std::isdigit(static_cast<unsigned char>(p.back()))) {
        stress = p.back();
        p.pop_back();
    }
    const std::string up = upper(p);
    if (stress == '0' && up == "AH") return "ax";
    if (stress == '0' && up == "ER") return "axr";
    const std::string lo = lower(p);
    for (const auto& m : phone_table()) {
        // A stress digit belongs on an ARPAbet vowel only ("T1" is no phone).
        if (lo == m.festival && (stress == 0 || (std::string(m.arpabet) == up && std::string("AEIOU").find(up[0]) != std::string::npos)))
            return lo;
    }
    return std::nullopt;
}

}  // namespace mofrag::align
