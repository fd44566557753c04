// Unit database file (DIR/units.mfdb), little-endian:
//   bytes 0–3   "MFDB"
//   bytes 4–7   uint32 version (1)
//   bytes 8–15  uint64 H, length of the JSON header that follows
//   H bytes     JSON: {"rate_hz", "markers": [{"name", "group", "vertex"?}],
//               "phones": [names by id], "takes": [{"name", "text", "frames",
//               "phones": [[label, start_s, end_s], …], "words": [[…], …]}],
//               optional "build": {"source", "head_frame_mm": {name: [x, y, z]}},
//               optional "additions": [{"time_utc", "takes", "diphones_before",
//               "diphones_after", "words_before", "words_after", "new_diphones"}]}
//   per take    frames × 3·#markers float64, row-major (frame n: x0 y0 z0 x1 …), mm
//   uint64 n, then int32 text[n], int32 sa[n], int32 lcp[n]: the phone sequence (ids, then
//               one separator id = #phones + take per take) and its suffix array and LCP.
#include "synth/unit_database.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>

#include "core/error.h"
#include "replay/file_write.h"
#include "synth/phones.h"

namespace mofrag::synth {

namespace {

constexpr char kMagic[4] = {'M', 'F', 'D', 'B'};
constexpr std::uint32_t kVersion = 1;

std::string fmt_s(double v) {
    std::ostringstream o;
    o.precision(4);
    o << v;
    return o.str();
}

}  // namespace

namespace {

// The checks of build() and append() on one take; tiles its phones.
void check_take(CorpusTake& t, int cols, double rate_hz) {
    if (t.X.cols() != cols)
        throw Error("take " + t.name + ": " + std::to_string(t.X.cols() / 3) + " markers, the corpus has " +
                    std::to_string(cols / 3));
    if (t.X.rows() < 2) throw Error("take " + t.name + ": fewer than 2 frames");
    if (!t.X.allFinite()) throw Error("take " + t.name + ": non-finite marker positions");
    if (t.phones.empty()) throw Error("take " + t.name + ": no phone labels (missing or empty phones tier)");
    const double dur = t.duration_s(rate_hz);
    double last = 0;
    for (const auto& p : t.phones) last = std::max(last, p.end_s);
    if (last > dur + 1.0 / rate_hz + 1e-9)
        throw Error("take " + t.name + ": its phone labels end at " + fmt_s(last) + " s but its motion lasts " +
                    fmt_s(dur) + " s (" + std::to_string(t.X.rows()) + " frames at " + fmt_s(rate_hz) +
                    " Hz): the TextGrid does not match the take");
    t.phones = tile_phones(t.phones, dur);
    if (!t.phones.empty() && t.phones.back().end_s > dur) t.phones.back().end_s = dur;
    if (t.phones.empty()) throw Error("take " + t.name + ": no usable phone labels");
}

}  // namespace

UnitDatabase UnitDatabase::build(MarkerLayout layout, double rate_hz, std::vector<CorpusTake> takes) {
    if (takes.empty()) throw Error("the corpus has no takes: nothing to build a unit database from");
    if (!(rate_hz > 0)) throw Error("corpus frame rate must be > 0, got " + fmt_s(rate_hz));
    if (layout.empty()) throw Error("the corpus has no markers");
    UnitDatabase db;
    db.layout_ = std::move(layout);
    db.rate_hz_ = rate_hz;
    const int cols = 3 * db.layout_.size();
    std::set<std::string> names;
    for (auto& t : takes) {
        check_take(t, cols, rate_hz);
        if (!names.insert(t.name).second) throw Error("two takes are named " + t.name);
    }
    db.takes_ = std::move(takes);
    db.index_phones();
    db.finish_build();
    return db;
}

void UnitDatabase::append(std::vector<CorpusTake> takes) {
    const int cols = 3 * layout_.size();
    std::set<std::string> names;
    for (const auto& t : takes_) names.insert(t.name);
    for (auto& t : takes) {
        check_take(t, cols, rate_hz_);
        if (!names.insert(t.name).second) throw Error("the corpus already has a take named " + t.name);
    }
    for (auto& t : takes) {
        const auto at = std::upper_bound(takes_.begin(), takes_.end(), t.name,
                                         [](const std::string& name, const CorpusTake& o) { return name < o.name; });
        takes_.insert(at, std::move(t));
    }
    // The index is over phone ids in name order and one separator per take: both shift when
    // a take or a new phone comes in, so it is rebuilt from the labels (no motion is read).
    index_phones();
    finish_build();
}

void UnitDatabase::index_phones() {
    std::set<std::string> phone_names;
    for (const auto& t : takes_)
        for (const auto& p : t.phones) phone_names.insert(p.label);
    phones_.assign(phone_names.begin(), phone_names.end());
    phone_ids_.clear();
    for (size_t i = 0; i < phones_.size(); ++i) phone_ids_[phones_[i]] = static_cast<int>(i);
    std::vector<std::int32_t> text;
    const auto np = static_cast<std::int32_t>(phones_.size());
    for (size_t k = 0; k < takes_.size(); ++k) {
        for (const auto& p : takes_[k].phones) text.push_back(phone_ids_[p.label]);
        text.push_back(np + static_cast<std::int32_t>(k));
    }
    index_ = SuffixArray(std::move(text));
}

void UnitDatabase::finish_build() {
    phone_ids_.clear();
    for (size_t i = 0; i < phones_.size(); ++i) phone_ids_[phones_[i]] = static_cast<int>(i);
    const int n = index_.size();
    pos_take_.assign(static_cast<size_t>(n), -1);
    pos_phone_.assign(static_cast<size_t>(n), -1);
    take_offset_.clear();
    int pos = 0;
    for (size_t k = 0; k < takes_.size(); ++k) {
        take_offset_.push_back(pos);
        for (size_t j = 0; j < takes_[k].phones.size(); ++j, ++pos) {
            pos_take_[static_cast<size_t>(pos)] = static_cast<std::int32_t>(k);
            pos_phone_[static_cast<size_t>(pos)] = static_cast<std::int32_t>(j);
        }
        ++pos;  // separator
    }
    MOFRAG_ASSERT(pos == n);
    // Cost scales: how far markers move from their mean pose, and how fast.
    double pos_sum = 0, vel_sum = 0;
    double pos_count = 0, vel_count = 0;
    for (const auto& t : takes_) {
        const Eigen::RowVectorXd mean = t.X.colwise().mean();
        pos_sum += (t.X.rowwise() - mean).squaredNorm();
        pos_count += static_cast<double>(t.X.size());
        if (t.X.rows() > 1) {
            vel_sum += (t.X.bottomRows(t.X.rows() - 1) - t.X.topRows(t.X.rows() - 1)).squaredNorm() * rate_hz_ * rate_hz_;
            vel_count += static_cast<double>((t.X.rows() - 1) * t.X.cols());
        }
    }
    position_scale_ = pos_count > 0 ? std::max(1e-3, std::sqrt(pos_sum / pos_count)) : 1;
    velocity_scale_ = vel_count > 0 ? std::max(1e-3, std::sqrt(vel_sum / vel_count)) : 1;
    join_columns_.clear();
    for (int i = 0; i < layout_.size(); ++i) {
        const auto g = layout_[i].group;
        if (g == MarkerGroup::LipUpper || g == MarkerGroup::LipLower || g == MarkerGroup::Jaw ||
            g == MarkerGroup::Chin || g == MarkerGroup::Cheek)
            for (int c = 0; c < 3; ++c) join_columns_.push_back(3 * i + c);
    }
    if (join_columns_.empty())
        for (int c = 0; c < 3 * layout_.size(); ++c) join_columns_.push_back(c);
}

int UnitDatabase::take_index(const std::string& name) const {
    for (size_t k = 0; k < takes_.size(); ++k)
        if (takes_[k].name == name) return static_cast<int>(k);
    return -1;
}

int UnitDatabase::phone_id(const std::string& phone) const {
    auto it = phone_ids_.find(phone);
    return it == phone_ids_.end() ? -1 : it->second;
}

std::span<const std::int32_t> UnitDatabase::take_phone_ids(int take) const {
    const auto off = static_cast<size_t>(take_offset_[static_cast<size_t>(take)]);
    return std::span<const std::int32_t>(index_.text().data() + off, takes_[static_cast<size_t>(take)].phones.size());
}

std::vector<SuffixArray::Range> UnitDatabase::prefix_ranges(std::span<const std::int32_t> target) const {
    return index_.prefix_ranges(target);
}

std::vector<Occurrence> UnitDatabase::occurrences(SuffixArray::Range range, int limit) const {
    std::vector<Occurrence> out;
    const int end = limit < 0 ? range.hi : std::min(range.hi, range.lo + limit);
    out.reserve(static_cast<size_t>(std::max(0, end - range.lo)));
    for (int r = range.lo; r < end; ++r) {
        const auto p = static_cast<size_t>(index_.sa()[static_cast<size_t>(r)]);
        if (pos_take_[p] < 0) continue;  // a bare separator suffix (never for a phone pattern)
        out.push_back({pos_take_[p], pos_phone_[p]});
    }
    return out;
}

std::vector<Occurrence> UnitDatabase::find(std::span<const std::int32_t> phones) const {
    for (auto id : phones)
        if (id < 0) return {};
    return occurrences(index_.find(phones));
}

Coverage UnitDatabase::coverage(const std::vector<std::string>& phone_set) const {
    Coverage c;
    c.takes = take_count();
    std::set<std::string> set;
    for (const auto& p : phone_set) set.insert(normalise_phone(p));
    if (set.empty()) set.insert(phones_.begin(), phones_.end());
    c.phone_set.assign(set.begin(), set.end());
    std::set<std::pair<std::string, std::string>> present;
    for (const auto& t : takes_) {
        c.phones += static_cast<int>(t.phones.size());
        c.words += static_cast<int>(t.words.size());
        for (size_t j = 0; j < t.phones.size(); ++j) {
            if (is_syllable_nucleus(t.phones[j].label)) ++c.syllables;
            if (j + 1 < t.phones.size()) {
                ++c.diphones;
                present.insert({t.phones[j].label, t.phones[j + 1].label});
            }
        }
    }
    for (const auto& p : c.phone_set)
        if (!phone_ids_.count(p)) c.missing_phones.push_back(p);
    c.present.assign(present.begin(), present.end());
    c.distinct_diphones = static_cast<int>(present.size());
    const auto s = static_cast<int>(c.phone_set.size());
    c.possible_diphones = s * s - (set.count("pau") ? 1 : 0);
    for (auto l : index_.lcp()) c.longest_repeat = std::max(c.longest_repeat, static_cast<int>(l));
    return c;
}

// ---------------------------------------------------------------------------------------
// Storage

namespace {

template <typename T>
void put(std::ostream& out, const T& v) {
    out.write(reinterpret_cast<const char*>(&v), sizeof(T));
}

nlohmann::json segments_json(const std::vector<Segment>& segs) {
    auto a = nlohmann::json::array();
    for (const auto& s : segs) a.push_back({s.label, s.start_s, s.end_s});
    return a;
}

class Reader {
public:
    Reader(std::string bytes, std::filesystem::path path) : b_(std::move(bytes)), path_(std::move(path)) {}
    template <typename T>
    T get(const char* what) {
        need(sizeof(T), what);
        T v;
        std::memcpy(&v, b_.data() + pos_, sizeof(T));
        pos_ += sizeof(T);
        return v;
    }
    void need(std::uint64_t n, const char* what) {
        if (n > b_.size() - pos_)
            throw FormatError(path_, static_cast<std::int64_t>(pos_),
                              std::string("file ends inside ") + what + " (needs " + std::to_string(n) +
                                  " bytes, " + std::to_string(b_.size() - pos_) + " left)");
    }
    const char* take(std::uint64_t n, const char* what) {
        need(n, what);
        const char* p = b_.data() + pos_;
        pos_ += n;
        return p;
    }
    size_t pos() const { return pos_; }
    size_t size() const { return b_.size(); }
    const std::filesystem::path& path() const { return path_; }

private:
    std::string b_;
    std::filesystem::path path_;
    size_t pos_ = 0;
};

std::vector<Segment> segments_from(const nlohmann::json& a, Reader& r, const std::string& what) {
    std::vector<Segment> out;
    if (!a.is_array()) throw FormatError(r.path(), what + " is not an array");
    for (const auto& s : a) {
        if (!s.is_array() || s.size() != 3 || !s[0].is_string() || !s[1].is_number() || !s[2].is_number())
            throw FormatError(r.path(), what + ": each segment must be [label, start_s, end_s]");
        out.push_back({s[0].get<std::string>(), s[1].get<double>(), s[2].get<double>()});
    }
    return out;
}

}  // namespace

void UnitDatabase::save(const std::filesystem::path& path) const {
    nlohmann::json h;
    h["rate_hz"] = rate_hz_;
    auto markers = nlohmann::json::array();
    for (const auto& m : layout_.markers()) {
        nlohmann::json j{{"name", m.name}, {"group", std::string(group_name(m.group))}};
        if (m.vertex) j["vertex"] = *m.vertex;
        markers.push_back(j);
    }
    h["markers"] = markers;
    h["phones"] = phones_;
    auto takes = nlohmann::json::array();
    for (const auto& t : takes_)
        takes.push_back({{"name", t.name}, {"text", t.text}, {"frames", t.X.rows()},
                         {"phones", segments_json(t.phones)}, {"words", segments_json(t.words)}});
    h["takes"] = takes;
    if (!build_info_.source.empty()) {
        nlohmann::json frame = nlohmann::json::object();
        for (const auto& [name, p] : build_info_.head_frame) frame[name] = {p.x(), p.y(), p.z()};
        h["build"] = {{"source", build_info_.source}, {"head_frame_mm", frame}};
    }
    auto adds = nlohmann::json::array();
    for (const auto& a : additions_)
        adds.push_back({{"time_utc", a.time_utc}, {"takes", a.takes}, {"diphones_before", a.diphones_before},
                        {"diphones_after", a.diphones_after}, {"words_before", a.words_before},
                        {"words_after", a.words_after}, {"new_diphones", a.new_diphones}});
    if (!additions_.empty()) h["additions"] = adds;
    const std::string header = h.dump();
    std::ostringstream out(std::ios::binary);
    out.write(kMagic, 4);
    put(out, kVersion);
    put(out, static_cast<std::uint64_t>(header.size()));
    out.write(header.data(), static_cast<std::streamsize>(header.size()));
    for (const auto& t : takes_) {
        const Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> R = t.X;
        out.write(reinterpret_cast<const char*>(R.data()), static_cast<std::streamsize>(R.size() * sizeof(double)));
    }
    put(out, static_cast<std::uint64_t>(index_.size()));
    for (const auto* v : {&index_.text(), &index_.sa(), &index_.lcp()})
        out.write(reinterpret_cast<const char*>(v->data()), static_cast<std::streamsize>(v->size() * 4));
    // PATH.tmp, renamed over PATH: a failed write leaves the old database and no temp file.
    replay::replace_file_bytes(path, out.view());
}

UnitDatabase UnitDatabase::load(const std::filesystem::path& path) {
    std::ifstream in(path, std::ios::binary);
    if (!in) throw IoError(path, "cannot open (build it with `mofrag corpus build`)");
    std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    Reader r(std::move(bytes), path);
    const char* magic = r.take(4, "the magic number");
    if (std::memcmp(magic, kMagic, 4) != 0) throw FormatError(path, 0, "not a unit database (expected \"MFDB\")");
    const auto version = r.get<std::uint32_t>("the version");
    if (version != kVersion)
        throw FormatError(path, 4, "unit database version " + std::to_string(version) + ", this build reads " +
                                       std::to_string(kVersion) + " (rebuild with `mofrag corpus build`)");
    const auto hlen = r.get<std::uint64_t>("the header length");
    const size_t hpos = r.pos();
    const char* hp = r.take(hlen, "the JSON header");
    nlohmann::json h;
    try {
        h = nlohmann::json::parse(hp, hp + hlen);
    } catch (const std::exception& e) {
        throw FormatError(path, static_cast<std::int64_t>(hpos), std::string("bad JSON header: ") + e.what());
    }
    UnitDatabase db;
    try {
        db.rate_hz_ = h.at("rate_hz").get<double>();
        std::vector<MarkerInfo> markers;
        for (const auto& m : h.at("markers")) {
            MarkerInfo info{m.at("name").get<std::string>(),
                            group_from_name(m.at("group").get<std::string>()).value_or(MarkerGroup::Other),
                            std::nullopt};
            if (m.contains("vertex")) info.vertex = m["vertex"].get<int>();
            markers.push_back(std::move(info));
        }
        db.layout_ = MarkerLayout(std::move(markers));
        db.phones_ = h.at("phones").get<std::vector<std::string>>();
        const auto cols = static_cast<std::int64_t>(3 * db.layout_.size());
        for (const auto& t : h.at("takes")) {
            CorpusTake ct;
            ct.name = t.at("name").get<std::string>();
            ct.text = t.value("text", std::string());
            const auto frames = t.at("frames").get<std::int64_t>();
            if (frames < 0 || frames > (std::int64_t{1} << 31)) throw FormatError(path, "take " + ct.name + ": bad frame count");
            ct.phones = segments_from(t.at("phones"), r, "take " + ct.name + " phones");
            ct.words = segments_from(t.at("words"), r, "take " + ct.name + " words");
            ct.X.resize(frames, cols);
            db.takes_.push_back(std::move(ct));
        }
        if (h.contains("build")) {
            const auto& b = h["build"];
            db.build_info_.source = b.at("source").get<std::string>();
            for (const auto& [name, p] : b.at("head_frame_mm").items()) {
                const auto v = p.get<std::vector<double>>();
                if (v.size() != 3) throw FormatError(path, "build.head_frame_mm." + name + " must be [x, y, z]");
                db.build_info_.head_frame[name] = Eigen::Vector3d(v[0], v[1], v[2]);
            }
        }
        if (h.contains("additions"))
            for (const auto& a : h["additions"])
                db.additions_.push_back({a.at("time_utc").get<std::string>(),
                                         a.at("takes").get<std::vector<std::string>>(),
                                         a.at("diphones_before").get<int>(), a.at("diphones_after").get<int>(),
                                         a.at("words_before").get<int>(), a.at("words_after").get<int>(),
                                         a.at("new_diphones").get<std::vector<std::string>>()});
    } catch (const nlohmann::json::exception& e) {
        throw FormatError(path, static_cast<std::int64_t>(hpos), std::string("bad header: ") + e.what());
    }
    if (!(db.rate_hz_ > 0) || db.layout_.empty() || db.takes_.empty())
        throw FormatError(path, static_cast<std::int64_t>(hpos), "header has no rate, markers or takes");
    for (auto& t : db.takes_) {
        const auto n = static_cast<std::uint64_t>(t.X.size()) * sizeof(double);
        const char* p = r.take(n, ("the motion of take " + t.name).c_str());
        // The motion block sits at any byte offset of the file: copy it out rather than
        // reading doubles through a misaligned pointer.
        Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> m(t.X.rows(), t.X.cols());
        if (n > 0) std::memcpy(m.data(), p, n);
        t.X = m;
    }
    const auto n = r.get<std::uint64_t>("the index length");
    std::uint64_t expect = 0;
    for (const auto& t : db.takes_) expect += t.phones.size() + 1;
    if (n != expect)
        throw FormatError(path, static_cast<std::int64_t>(r.pos() - 8),
                          "index has " + std::to_string(n) + " symbols, the takes have " + std::to_string(expect));
    std::vector<std::int32_t> arr[3];
    for (auto& a : arr) {
        const char* p = r.take(n * 4, "the index");
        a.resize(n);
        std::memcpy(a.data(), p, n * 4);
    }
    if (r.pos() != r.size())
        throw FormatError(path, static_cast<std::int64_t>(r.pos()), "unexpected bytes after the index");
    for (auto v : arr[1])
        if (v < 0 || static_cast<std::uint64_t>(v) >= n)
            throw FormatError(path, "suffix array entry out of range");
    // The phone sequence must agree with the stored labels.
    size_t pos = 0;
    const auto np = static_cast<std::int32_t>(db.phones_.size());
    std::map<std::string, int> ids;
    for (size_t i = 0; i < db.phones_.size(); ++i) ids[db.phones_[i]] = static_cast<int>(i);
    for (size_t k = 0; k < db.takes_.size(); ++k) {
        for (const auto& p : db.takes_[k].phones) {
            auto it = ids.find(p.label);
            if (it == ids.end() || arr[0][pos] != it->second)
                throw FormatError(path, "index does not match the phone labels of take " + db.takes_[k].name);
            ++pos;
        }
        if (arr[0][pos++] != np + static_cast<std::int32_t>(k))
            throw FormatError(path, "index separator missing after take " + db.takes_[k].name);
    }
    db.index_ = SuffixArray(std::move(arr[0]), std::move(arr[1]), std::move(arr[2]));
    db.finish_build();
    return db;
}

}  // namespace mofrag::synth
