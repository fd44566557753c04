#include "synth/synthetic_corpus.h"

#include <cmath>
#include <map>
#include <numbers>
#include <algorithm>
#include <random>
#include <set>
#include <sstream>

#include "core/error.h"

namespace mofrag::synth {

namespace {

const std::map<std::string, std::string>& lexicon() {
    static const std::map<std::string, std::string> kLex{
        {"the", "dh ax"}, {"time", "t ay m"}, {"is", "ih z"}, {"now", "n aw"},
        {"exactly", "ih g z ae k t l iy"}, {"just", "jh ah s t"}, {"after", "aa f t ax"},
        {"a", "ax"}, {"little", "l ih t ax l"}, {"almost", "ao l m ow s t"},
        {"five", "f ay v"}, {"ten", "t eh n"}, {"quarter", "k w ao t ax"}, {"twenty", "t w eh n t iy"},
        {"twenty-five", "t w eh n t iy f ay v"}, {"half", "hh aa f"}, {"past", "p aa s t"}, {"to", "t uw"},
        {"one", "w ah n"}, {"two", "t uw"}, {"three", "th r iy"}, {"four", "f ao"}, {"six", "s ih k s"},
        {"seven", "s eh v ax n"}, {"eight", "ey t"}, {"nine", "n ay n"}, {"eleven", "ih l eh v ax n"},
        {"twelve", "t w eh l v"}, {"in", "ih n"}, {"morning", "m ao n ih ng"},
        {"afternoon", "aa f t ax n uw n"}, {"am", "ey eh m"}, {"pm", "p iy eh m"},
    };
    return kLex;
}

std::uint64_t mix(std::uint64_t x) {
    x += 0x9e3779b97f4a7c15ULL;
    x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ULL;
    x = (x ^ (x >> 27)) * 0x94d049bb133111ebULL;
    return x ^ (x >> 31);
}

}  // namespace

std::vector<std::string> sentence_phones(const std::string& sentence) {
    std::vector<std::string> out{"pau"};
    std::istringstream in(sentence);
    std::string w;
    while (in >> w) {
        auto it = lexicon().find(w);
        if (it == lexicon().end()) throw Error("synthetic lexicon has no word '" + w + "'");
        std::istringstream ph(it->second);
        std::string p;
        while (ph >> p) out.push_back(p);
    }
    out.push_back("pau");
    return out;
}

std::vector<std::string> grammar_sentences() {
    const char* mods[] = {"exactly", "just after", "a little after", "almost"};
    const char* mins[] = {"", "five past", "ten past", "quarter past", "twenty past", "twenty-five past", "half past",
                          "twenty-five to", "twenty to", "quarter to", "ten to", "five to"};
    const char* hours[] = {"one", "two", "three", "four", "five", "six", "seven", "eight", "nine", "ten", "eleven", "twelve"};
    const char* parts[] = {"in the morning", "in the afternoon", "am", "pm"};
    std::vector<std::string> out;
    for (auto m : mods)
        for (auto mi : mins)
            for (auto h : hours)
                for (auto p : parts) {
                    std::string s = std::string("the time is now ") + m + " ";
                    if (*mi) s += std::string(mi) + " ";
                    s += std::string(h) + " " + p;
                    out.push_back(s);
                }
    return out;
}

MarkerLayout synthetic_layout(int markers) {
    std::vector<MarkerInfo> m;
    for (int i = 0; i < markers; ++i) {
        MarkerGroup g = MarkerGroup::Cheek;
        if (i < markers / 4) g = MarkerGroup::LipUpper;
        else if (i < markers / 2) g = MarkerGroup::LipLower;
        // Appended rather than "M" + to_string(i): GCC 12 at -O3 warns (wrongly) that the
        // insert inside operator+(const char*, string&&) may overflow (stringop-overflow).
        std::string name = "M";
        name += std::to_string(i);
        m.push_back({std::move(name), g, std::nullopt});
    }
    return MarkerLayout(std::move(m));
}

Eigen::VectorXd phone_pose(const std::string& phone, int markers, double scale_mm, std::uint64_t seed) {
    std::uint64_t h = mix(seed);
    for (char c : phone) h = mix(h ^ static_cast<unsigned char>(c));
    std::mt19937_64 rng(h);
    std::normal_distribution<double> n(0, scale_mm);
    Eigen::VectorXd p(3 * markers);
    for (int i = 0; i < 3 * markers; ++i) p[i] = (phone == "pau" ? 0.3 : 1.0) * n(rng) + 10.0 * (i % 7);
    return p;
}

Eigen::MatrixXd phone_trajectory(const std::vector<PhoneSegment>& phones, int frames, double rate_hz, int markers,
                                 double scale_mm, std::uint64_t seed) {
    // Within phone k the pose depends only on the progress through the phone: eased from the
    // boundary pose (mean of phones k-1 and k) to the phone's pose at its middle and on to the
    // next boundary pose. A per-phone linear time warp therefore maps one take's motion onto
    // another's exactly, which is what lets tests know the right answer for new sentences.
    const int D = 3 * markers;
    Eigen::MatrixXd X(frames, D);
    std::vector<Eigen::VectorXd> poses;
    for (const auto& p : phones) poses.push_back(phone_pose(p.label, markers, scale_mm, seed));
    const size_t n = phones.size();
    auto boundary = [&](size_t k) -> Eigen::VectorXd {  // pose at the start of phone k
        if (k == 0) return poses.front();
        if (k >= n) return poses.back();
        return 0.5 * (poses[k - 1] + poses[k]);
    };
    size_t k = 0;
    for (int f = 0; f < frames; ++f) {
        const double t = f / rate_hz;
        while (k + 1 < n && t >= phones[k].end_s) ++k;
        const auto& p = phones[k];
        const double s = std::clamp((t - p.start_s) / p.duration(), 0.0, 1.0);
        auto ease = [](double u) { return 0.5 * (1 - std::cos(std::numbers::pi * u)); };
        if (s < 0.5) {
            const double g = ease(2 * s);
            X.row(f) = ((1 - g) * boundary(k) + g * poses[k]).transpose();
        } else {
            const double g = ease(2 * s - 1);
            X.row(f) = ((1 - g) * poses[k] + g * boundary(k + 1)).transpose();
        }
    }
    return X;
}

CorpusTake synthetic_take(const std::string& name, const std::string& sentence, const SyntheticCorpusOptions& o,
                          std::uint64_t take_seed) {
    std::mt19937_64 rng(mix(o.seed ^ mix(take_seed)));
    std::uniform_real_distribution<double> dur(0.055, 0.16), pause(0.15, 0.30);
    CorpusTake t;
    t.name = name;
    t.text = sentence;
    double time = 0;
    std::vector<std::string> ph = sentence_phones(sentence);
    for (const auto& p : ph) {
        const double d = p == "pau" ? pause(rng) : dur(rng);
        // Phone boundaries on the frame grid keep tests exact; real corpora need not be.
        const double end = std::round((time + d) * o.rate_hz) / o.rate_hz;
        t.phones.push_back({p, time, end});
        time = end;
    }
    std::istringstream in(sentence);
    std::string w;
    size_t j = 1;
    while (in >> w) {
        const size_t count = sentence_phones(w).size() - 2;
        t.words.push_back({w, t.phones[j].start_s, t.phones[j + count - 1].end_s});
        j += count;
    }
    const int frames = static_cast<int>(std::lround(time * o.rate_hz));
    t.X = phone_trajectory(t.phones, frames, o.rate_hz, o.markers, o.pose_scale_mm, o.seed);
    if (o.noise_mm > 0) {
        std::normal_distribution<double> n(0, o.noise_mm);
        for (int i = 0; i < t.X.size(); ++i) t.X.data()[i] += n(rng);
    }
    return t;
}

std::vector<CorpusTake> synthetic_corpus(const SyntheticCorpusOptions& o) {
    const auto all = grammar_sentences();
    std::mt19937_64 rng(mix(o.seed));
    std::vector<std::string> chosen;
    if (o.cover_diphones) {
        std::vector<size_t> order(all.size());
        for (size_t i = 0; i < order.size(); ++i) order[i] = i;
        std::shuffle(order.begin(), order.end(), rng);
        std::set<std::pair<std::string, std::string>> seen;
        for (size_t i : order) {
            if (static_cast<int>(chosen.size()) >= o.sentences) break;
            const auto ph = sentence_phones(all[i]);
            bool adds = false;
            for (size_t j = 0; j + 1 < ph.size(); ++j) adds |= seen.insert({ph[j], ph[j + 1]}).second;
            if (adds) chosen.push_back(all[i]);
        }
    }
    while (static_cast<int>(chosen.size()) < o.sentences) chosen.push_back(all[rng() % all.size()]);
    std::vector<CorpusTake> out;
    for (int i = 0; i < o.sentences; ++i) {
        char name[16];
        std::snprintf(name, sizeof name, "s%04d", i);
        out.push_back(synthetic_take(name, chosen[static_cast<size_t>(i)], o, static_cast<std::uint64_t>(i)));
    }
    return out;
}

}  // namespace mofrag::synth
