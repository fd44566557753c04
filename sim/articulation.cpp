#include "sim/articulation.h"

#include <algorithm>
#include <array>
#include <cctype>
#include <cmath>
#include <map>
#include <random>

#include "core/error.h"

namespace mofrag::sim {

namespace {

// How much faster a lip seal opens than it closes (see articulate()).
constexpr double kSealReleaseSpeedup = 2.0;

enum Ch {
    kJawOpen, kMouthClose, kFunnel, kPucker, kSmileL, kSmileR, kStretchL, kStretchR, kRollLower,
    kRollUpper, kShrugLower, kShrugUpper, kPressL, kPressR, kLowerDownL, kLowerDownR, kUpperUpL,
    kUpperUpR, kBrowInnerUp, kCheekPuff, kChannelCount
};

// Articulator group of each channel (mouthClose is derived from the Seal trajectory).
constexpr std::array<Articulator, kChannelCount> kGroup{
    Articulator::Jaw,    Articulator::Seal,   Articulator::Round,  Articulator::Round,
    Articulator::Spread, Articulator::Spread, Articulator::Spread, Articulator::Spread,
    Articulator::Tuck,   Articulator::Tuck,   Articulator::Seal,   Articulator::Tuck,
    Articulator::Seal,   Articulator::Seal,   Articulator::Jaw,    Articulator::Jaw,
    Articulator::Tuck,   Articulator::Tuck,   Articulator::Brow,   Articulator::Seal};

// Channel values a phone target asks for (index kMouthClose carries `seal`).
std::array<double, kChannelCount> channel_targets(const PhoneTarget& t) {
    std::array<double, kChannelCount> v{};
    v[kJawOpen] = t.jaw;
    v[kMouthClose] = t.seal;
    v[kFunnel] = t.funnel;
    v[kPucker] = t.pucker;
    v[kSmileL] = v[kSmileR] = t.smile;
    v[kStretchL] = v[kStretchR] = t.stretch;
    v[kRollLower] = t.roll_lower;
    v[kRollUpper] = t.roll_upper;
    v[kShrugLower] = t.shrug_lower;
    v[kShrugUpper] = 0;
    v[kPressL] = v[kPressR] = t.press;
    v[kLowerDownL] = v[kLowerDownR] = t.lower_down;
    v[kUpperUpL] = v[kUpperUpR] = t.upper_up;
    v[kBrowInnerUp] = 0;
    v[kCheekPuff] = t.puff;
    return v;
}

struct Row {
    const char* phone;
    double jaw, seal, funnel, pucker, smile, stretch, roll_lower, roll_upper, shrug_lower, upper_up,
        lower_down, press, puff;
    std::array<double, 6> dom;  // Jaw, Seal, Round, Spread, Tuck, Brow
    double round_ahead;
};

// The phone table (see articulation.h). Dominance: how firmly a phone holds an articulator.
// Vowels hold the jaw and lip shape moderately; bilabials and labiodentals hold the lips
// firmly; tongue consonants leave the lips to their neighbours (low lip dominance), which is
// what lets rounding and spreading spread across them.
const std::vector<Row>& rows() {
    static const std::vector<Row> r = {
        //  phone  jaw  seal  fun  puck smile str  rlo  rup  shr  uup  ldn  prs  puff   Jaw  Seal Round Spr Tuck Brow  ahead
        {"aa", 0.55, 0, 0.05, 0, 0.05, 0.05, 0, 0, 0, 0.10, 0.25, 0, 0, {0.70, 0.9, 0.30, 0.3, 0.3, 0.1}, 0},
        {"ae", 0.45, 0, 0, 0, 0.20, 0.25, 0, 0, 0, 0.15, 0.20, 0, 0, {0.65, 0.9, 0.30, 0.5, 0.3, 0.1}, 0},
        {"ah", 0.40, 0, 0.05, 0, 0.05, 0.05, 0, 0, 0, 0.05, 0.15, 0, 0, {0.60, 0.9, 0.25, 0.3, 0.3, 0.1}, 0},
        {"ao", 0.48, 0, 0.40, 0.20, 0, 0, 0, 0, 0, 0, 0.15, 0, 0, {0.65, 0.9, 0.60, 0.3, 0.3, 0.1}, 0.10},
        {"aw", 0.48, 0, 0.30, 0.30, 0, 0, 0, 0, 0, 0, 0.15, 0, 0, {0.65, 0.9, 0.55, 0.3, 0.3, 0.1}, 0.08},
        {"ax", 0.25, 0, 0.05, 0, 0.05, 0, 0, 0, 0, 0, 0.05, 0, 0, {0.35, 0.8, 0.15, 0.2, 0.2, 0.1}, 0},
        {"axr", 0.25, 0, 0.30, 0.15, 0, 0, 0, 0, 0, 0, 0, 0, 0, {0.40, 0.8, 0.40, 0.2, 0.2, 0.1}, 0.05},
        {"ay", 0.45, 0, 0, 0, 0.20, 0.10, 0, 0, 0, 0.10, 0.15, 0, 0, {0.65, 0.9, 0.30, 0.5, 0.3, 0.1}, 0},
        {"eh", 0.35, 0, 0, 0, 0.15, 0.20, 0, 0, 0, 0.10, 0.10, 0, 0, {0.60, 0.9, 0.30, 0.5, 0.3, 0.1}, 0},
        {"er", 0.25, 0, 0.35, 0.20, 0, 0, 0, 0, 0, 0, 0, 0, 0, {0.45, 0.8, 0.50, 0.2, 0.2, 0.1}, 0.05},
        {"ey", 0.30, 0, 0, 0, 0.35, 0.20, 0, 0, 0, 0.05, 0.05, 0, 0, {0.55, 0.9, 0.30, 0.6, 0.3, 0.1}, 0},
        {"ih", 0.22, 0, 0, 0, 0.35, 0.15, 0, 0, 0, 0.05, 0, 0, 0, {0.50, 0.9, 0.30, 0.6, 0.3, 0.1}, 0},
        {"iy", 0.15, 0, 0, 0, 0.50, 0.25, 0, 0, 0, 0.05, 0, 0, 0, {0.55, 0.9, 0.35, 0.8, 0.3, 0.1}, 0},
        {"ow", 0.35, 0, 0.45, 0.35, 0, 0, 0, 0, 0, 0, 0, 0, 0, {0.55, 0.9, 0.80, 0.3, 0.3, 0.1}, 0.15},
        {"oy", 0.38, 0, 0.40, 0.30, 0.05, 0, 0, 0, 0, 0, 0.05, 0, 0, {0.55, 0.9, 0.70, 0.3, 0.3, 0.1}, 0.12},
        {"uh", 0.20, 0, 0.30, 0.40, 0, 0, 0, 0, 0, 0, 0, 0, 0, {0.50, 0.9, 0.70, 0.3, 0.3, 0.1}, 0.12},
        {"uw", 0.12, 0, 0.35, 0.75, 0, 0, 0, 0, 0, 0, 0, 0, 0, {0.55, 0.9, 0.90, 0.4, 0.3, 0.1}, 0.20},
        {"el", 0.20, 0, 0, 0, 0.05, 0, 0, 0, 0, 0, 0, 0, 0, {0.35, 0.3, 0.10, 0.1, 0.2, 0.1}, 0},
        {"em", 0.06, 1, 0, 0, 0, 0, 0, 0, 0.15, 0, 0, 0.20, 0, {0.80, 1.0, 0.10, 0.2, 0.6, 0.1}, 0},
        {"en", 0.15, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, {0.35, 0.3, 0.08, 0.1, 0.2, 0.1}, 0},
        // consonants
        {"p", 0.06, 1, 0, 0, 0, 0, 0, 0, 0.15, 0, 0, 0.35, 0.10, {0.85, 1.0, 0.10, 0.2, 0.7, 0.1}, 0},
        {"b", 0.06, 1, 0, 0, 0, 0, 0, 0, 0.15, 0, 0, 0.30, 0.08, {0.85, 1.0, 0.10, 0.2, 0.7, 0.1}, 0},
        {"m", 0.06, 1, 0, 0, 0, 0, 0, 0, 0.15, 0, 0, 0.20, 0, {0.80, 1.0, 0.10, 0.2, 0.6, 0.1}, 0},
        {"f", 0.10, 0, 0, 0, 0, 0.05, 0.55, 0.10, 0, 0.25, 0, 0, 0, {0.65, 0.7, 0.10, 0.2, 1.0, 0.1}, 0},
        {"v", 0.10, 0, 0, 0, 0, 0.05, 0.50, 0.10, 0, 0.25, 0, 0, 0, {0.65, 0.7, 0.10, 0.2, 1.0, 0.1}, 0},
        {"th", 0.14, 0, 0, 0, 0.05, 0, 0, 0, 0, 0.05, 0.05, 0, 0, {0.55, 0.3, 0.08, 0.1, 0.2, 0.1}, 0},
        {"dh", 0.12, 0, 0, 0, 0.05, 0, 0, 0, 0, 0.05, 0.05, 0, 0, {0.50, 0.3, 0.08, 0.1, 0.2, 0.1}, 0},
        {"s", 0.05, 0, 0, 0, 0.15, 0.20, 0, 0, 0, 0.05, 0, 0, 0, {0.85, 0.4, 0.10, 0.3, 0.3, 0.1}, 0},
        {"z", 0.05, 0, 0, 0, 0.15, 0.20, 0, 0, 0, 0.05, 0, 0, 0, {0.85, 0.4, 0.10, 0.3, 0.3, 0.1}, 0},
        {"sh", 0.07, 0, 0.50, 0.25, 0, 0, 0, 0, 0, 0.05, 0, 0, 0, {0.80, 0.4, 0.70, 0.3, 0.3, 0.1}, 0},
        {"zh", 0.07, 0, 0.50, 0.25, 0, 0, 0, 0, 0, 0.05, 0, 0, 0, {0.80, 0.4, 0.70, 0.3, 0.3, 0.1}, 0},
        {"ch", 0.07, 0, 0.45, 0.20, 0, 0, 0, 0, 0, 0.05, 0, 0, 0, {0.80, 0.4, 0.65, 0.3, 0.3, 0.1}, 0},
        {"jh", 0.07, 0, 0.45, 0.20, 0, 0, 0, 0, 0, 0.05, 0, 0, 0, {0.80, 0.4, 0.65, 0.3, 0.3, 0.1}, 0},
        {"t", 0.10, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, {0.50, 0.3, 0.05, 0.05, 0.2, 0.1}, 0},
        {"d", 0.10, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, {0.50, 0.3, 0.05, 0.05, 0.2, 0.1}, 0},
        {"n", 0.10, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, {0.45, 0.3, 0.05, 0.05, 0.2, 0.1}, 0},
        {"l", 0.16, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, {0.40, 0.3, 0.05, 0.05, 0.2, 0.1}, 0},
        {"dx", 0.12, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, {0.35, 0.3, 0.05, 0.05, 0.2, 0.1}, 0},
        {"nx", 0.12, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, {0.35, 0.3, 0.05, 0.05, 0.2, 0.1}, 0},
        {"k", 0.18, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, {0.45, 0.3, 0.05, 0.05, 0.2, 0.1}, 0},
        {"g", 0.18, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, {0.45, 0.3, 0.05, 0.05, 0.2, 0.1}, 0},
        {"ng", 0.16, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, {0.40, 0.3, 0.05, 0.05, 0.2, 0.1}, 0},
        {"hh", 0.25, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, {0.10, 0.2, 0.02, 0.02, 0.1, 0.1}, 0},
        {"hv", 0.25, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, {0.10, 0.2, 0.02, 0.02, 0.1, 0.1}, 0},
        {"w", 0.08, 0, 0.30, 0.80, 0, 0, 0, 0, 0, 0, 0, 0, 0, {0.55, 0.5, 0.95, 0.4, 0.3, 0.1}, 0.18},
        {"r", 0.12, 0, 0.35, 0.35, 0, 0, 0, 0, 0, 0, 0, 0, 0, {0.45, 0.4, 0.60, 0.2, 0.3, 0.1}, 0.10},
        {"y", 0.10, 0, 0, 0, 0.30, 0.10, 0, 0, 0, 0, 0, 0, 0, {0.50, 0.4, 0.20, 0.6, 0.3, 0.1}, 0},
        // silences: lips together, jaw at rest, weak hold so speech flows into them
        {"pau", 0.02, 1, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, {0.25, 0.30, 0.15, 0.15, 0.15, 0.1}, 0},
        {"h#", 0.02, 1, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, {0.25, 0.30, 0.15, 0.15, 0.15, 0.1}, 0},
        {"brth", 0.10, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, {0.25, 0.30, 0.15, 0.15, 0.15, 0.1}, 0},
    };
    return r;
}

// mrpa (British RP) names and other spellings → radio names.
const std::map<std::string, std::string>& aliases() {
    static const std::map<std::string, std::string> a = {
        {"@", "ax"},   {"@@", "er"},  {"a", "ae"},   {"e", "eh"},   {"i", "ih"},   {"o", "ao"},
        {"u", "uh"},   {"ii", "iy"},  {"uu", "uw"},  {"oo", "ao"},  {"ai", "ay"},  {"ei", "ey"},
        {"oi", "oy"},  {"au", "aw"},  {"ou", "ow"},  {"e@", "eh"},  {"i@", "iy"},  {"u@", "uw"},
        {"h", "hh"},   {"#", "pau"},  {"sil", "pau"}, {"sp", "pau"}, {"_", "pau"},  {"ix", "ih"},
        {"ux", "uw"},  {"ax-h", "ax"}, {"q", "t"},   {"hv", "hh"},  {"eng", "ng"},
    };
    return a;
}

PhoneTarget to_target(const Row& r) {
    PhoneTarget t;
    t.phone = r.phone;
    t.jaw = r.jaw;
    t.seal = r.seal;
    t.funnel = r.funnel;
    t.pucker = r.pucker;
    t.smile = r.smile;
    t.stretch = r.stretch;
    t.roll_lower = r.roll_lower;
    t.roll_upper = r.roll_upper;
    t.shrug_lower = r.shrug_lower;
    t.upper_up = r.upper_up;
    t.lower_down = r.lower_down;
    t.press = r.press;
    t.puff = r.puff;
    for (int k = 0; k < 6; ++k) t.dominance[k] = r.dom[static_cast<size_t>(k)];
    t.round_anticipation_s = r.round_ahead;
    return t;
}

}  // namespace

const std::vector<std::string>& articulation_channels() {
    static const std::vector<std::string> names = {
        "jawOpen",        "mouthClose",      "mouthFunnel",     "mouthPucker",     "mouthSmile_L",
        "mouthSmile_R",   "mouthStretch_L",  "mouthStretch_R",  "mouthRollLower",  "mouthRollUpper",
        "mouthShrugLower", "mouthShrugUpper", "mouthPress_L",   "mouthPress_R",    "mouthLowerDown_L",
        "mouthLowerDown_R", "mouthUpperUp_L", "mouthUpperUp_R", "browInnerUp",     "cheekPuff"};
    return names;
}

std::vector<PhoneTarget> phone_table() {
    std::vector<PhoneTarget> out;
    for (const Row& r : rows()) out.push_back(to_target(r));
    return out;
}

std::optional<PhoneTarget> phone_target(const std::string& phone) {
    std::string p;
    for (char c : phone)
        if (!std::isdigit(static_cast<unsigned char>(c))) p += static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
    auto find = [](const std::string& name) -> std::optional<PhoneTarget> {
        for (const Row& r : rows())
            if (name == r.phone) return to_target(r);
        return std::nullopt;
    };
    if (auto t = find(p)) return t;
    if (auto it = aliases().find(p); it != aliases().end()) {
        auto t = find(it->second);
        if (t) t->phone = p;
        return t;
    }
    return std::nullopt;
}

ActorStyle sample_style(std::uint64_t seed) {
    std::mt19937_64 rng(seed * 0x9E3779B97F4A7C15ull + 0x51ED2701ull);
    auto uni = [&](double a, double b) {
        return a + (b - a) * (static_cast<double>(rng() >> 11) * (1.0 / 9007199254740992.0));
    };
    ActorStyle s;
    s.duration_stretch = uni(0.88, 1.15);
    s.strength = uni(0.85, 1.15);
    s.jaw_gain = uni(0.85, 1.15);
    s.round_gain = uni(0.85, 1.15);
    s.asymmetry = uni(-0.1, 0.1);
    s.dynamics_scale = uni(0.85, 1.2);
    s.timing_jitter_s = uni(0.004, 0.012);
    s.brow_raise = uni(0.0, 0.35);
    s.seed = rng();
    return s;
}

bool ArticulationOptions::valid(std::string* why) const {
    auto bad = [&](const std::string& m) {
        if (why) *why = m;
        return false;
    };
    for (double tc : {jaw_time_constant_s, lip_time_constant_s, brow_time_constant_s})
        if (!(tc > 0.001 && tc < 1.0)) return bad("articulator time constants must be in (0.001, 1) s");
    if (!(lead_s < 1.0)) return bad("lead must be below 1 s");
    return true;
}

Eigen::MatrixXd articulate(const std::vector<PhoneSegment>& phones, const std::vector<WordSegment>& words,
                           double rate_hz, std::int64_t frame_count, const ActorStyle& style,
                           const ArticulationOptions& options) {
    std::string why;
    if (!options.valid(&why)) throw UsageError(why);
    if (!(rate_hz > 0)) throw UsageError("frame rate must be positive");
    const int nc = kChannelCount;
    Eigen::MatrixXd out = Eigen::MatrixXd::Zero(frame_count, nc);
    if (frame_count <= 0) return out;

    std::mt19937_64 rng(style.seed ^ 0xA5A5F00Dull);
    std::normal_distribution<double> normal(0.0, 1.0);

    struct Placed {
        double centre, half;
        std::array<double, kChannelCount> target;
        std::array<double, 6> dom;
        double ahead;
    };
    std::vector<Placed> placed;
    placed.reserve(phones.size());
    const double lr_left = 1 + 0.5 * style.asymmetry, lr_right = 1 - 0.5 * style.asymmetry;
    for (const PhoneSegment& s : phones) {
        auto t = phone_target(s.label);
        if (!t) throw Error("no articulation target for phone '" + s.label + "'");
        Placed p;
        const double d = std::max(1e-3, s.end_s - s.start_s);
        p.centre = 0.5 * (s.start_s + s.end_s) + std::clamp(style.timing_jitter_s * normal(rng), -0.25 * d, 0.25 * d);
        p.half = 0.5 * d;
        p.target = channel_targets(*t);
        const double jitter = 1 + 0.06 * std::clamp(normal(rng), -2.0, 2.0);
        for (int c = 0; c < nc; ++c) {
            if (c == kMouthClose) continue;  // closure is all-or-nothing
            double g = style.strength * jitter;
            if (kGroup[static_cast<size_t>(c)] == Articulator::Jaw) g *= style.jaw_gain;
            if (kGroup[static_cast<size_t>(c)] == Articulator::Round) g *= style.round_gain;
            p.target[static_cast<size_t>(c)] *= g;
        }
        for (int c : {kSmileL, kStretchL, kPressL, kLowerDownL, kUpperUpL}) p.target[static_cast<size_t>(c)] *= lr_left;
        for (int c : {kSmileR, kStretchR, kPressR, kLowerDownR, kUpperUpR}) p.target[static_cast<size_t>(c)] *= lr_right;
        for (int k = 0; k < 6; ++k) p.dom[static_cast<size_t>(k)] = t->dominance[k];
        p.ahead = t->round_anticipation_s;
        placed.push_back(p);
    }
    // Emphasis: the brows rise a little on one word of the take.
    double brow_start = 0, brow_end = 0;
    if (!words.empty() && style.brow_raise > 0) {
        const size_t w = static_cast<size_t>(rng() % words.size());
        brow_start = words[w].start_s;
        brow_end = words[w].end_s;
    }

    // Targets blended by dominance (Cohen–Massaro), on a fine time grid, then second-order
    // critically damped articulators driven by them, evaluated `lead` ahead so the motion
    // arrives on time instead of one filter delay late.
    const double dt = 0.001;
    const double t_end = static_cast<double>(frame_count) / rate_hz + 0.05;
    const int steps = static_cast<int>(std::ceil(t_end / dt)) + 1;
    std::array<double, 6> tau{};
    tau[static_cast<size_t>(Articulator::Jaw)] = options.jaw_time_constant_s;
    for (auto g : {Articulator::Round, Articulator::Spread, Articulator::Tuck})
        tau[static_cast<size_t>(g)] = options.lip_time_constant_s;
    // Closure and release are the fastest lip gestures.
    tau[static_cast<size_t>(Articulator::Seal)] = 0.65 * options.lip_time_constant_s;
    tau[static_cast<size_t>(Articulator::Brow)] = options.brow_time_constant_s;
    for (double& t : tau) t *= style.dynamics_scale;

    auto blended = [&](double t, int c) {
        const size_t g = static_cast<size_t>(kGroup[static_cast<size_t>(c)]);
        if (kGroup[static_cast<size_t>(c)] == Articulator::Brow) {
            return (t >= brow_start && t < brow_end) ? style.brow_raise : 0.0;
        }
        double num = 0, den = 0.02;  // a faint pull towards rest where nothing is said
        if (c == kMouthClose) num = 0.02;
        for (const Placed& p : placed) {
            // Lip closure is a brief, local gesture; other articulators spread wider.
            double spread = g == static_cast<size_t>(Articulator::Seal) ? 0.35 * p.half + 0.015 : 0.6 * p.half + 0.03;
            double dist = std::abs(t - p.centre) - 0.4 * p.half;
            if (g == static_cast<size_t>(Articulator::Round) && t < p.centre) spread += p.ahead;
            if (dist > 6 * spread) continue;
            double D = p.dom[g] * std::exp(-std::max(0.0, dist) / spread);
            num += D * p.target[static_cast<size_t>(c)];
            den += D;
        }
        return num / den;
    };

    std::vector<double> x(nc, 0.0), v(nc, 0.0);
    // Start at the first target so a take does not begin with a transient.
    for (int c = 0; c < nc; ++c) x[static_cast<size_t>(c)] = blended(0, c);
    std::int64_t frame = 0;
    for (int s = 0; s < steps && frame < frame_count; ++s) {
        const double t = s * dt;
        while (frame < frame_count && static_cast<double>(frame) / rate_hz <= t + 1e-12) {
            for (int c = 0; c < nc; ++c) out(frame, c) = x[static_cast<size_t>(c)];
            ++frame;
        }
        for (int c = 0; c < nc; ++c) {
            const Articulator g = kGroup[static_cast<size_t>(c)];
            const double tc = tau[static_cast<size_t>(g)];
            const double lead = options.lead_s >= 0 ? options.lead_s : 2 * tc;
            const double u = blended(t + lead, c);
            // A lip seal is released faster than it is made: the pressure built up behind the
            // closure and the lower lip's own depressors part the lips ahead of the slower
            // jaw, so the release runs kSealReleaseSpeedup times faster than the closure.
            const double w = (g == Articulator::Seal && u < x[static_cast<size_t>(c)] ? kSealReleaseSpeedup : 1.0) / tc;
            double& xc = x[static_cast<size_t>(c)];
            double& vc = v[static_cast<size_t>(c)];
            vc += dt * (w * w * (u - xc) - 2 * w * vc);
            xc += dt * vc;
        }
    }
    for (; frame < frame_count; ++frame)
        for (int c = 0; c < nc; ++c) out(frame, c) = x[static_cast<size_t>(c)];

    // Closure: the seal trajectory becomes mouthClose ≤ jawOpen; a seal above 0.4 is
    // full contact (lips meet even if the filtered trajectory falls short of 1).
    for (std::int64_t f = 0; f < frame_count; ++f) {
        for (int c = 0; c < nc; ++c) out(f, c) = std::clamp(out(f, c), 0.0, 1.0);
        const double seal = std::clamp((out(f, kMouthClose) - 0.1) / 0.3, 0.0, 1.0);
        out(f, kMouthClose) = seal * out(f, kJawOpen);
        // Sealed lips cannot also be pulled apart.
        for (int c : {kLowerDownL, kLowerDownR, kUpperUpL, kUpperUpR, kFunnel}) out(f, c) *= 1 - seal;
    }
    return out;
}

}  // namespace mofrag::sim
