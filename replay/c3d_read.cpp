// C3D reader. Format facts follow "The C3D File Format User Guide" (c3d.org): a 512-byte
// header block, a parameter section of 512-byte blocks wherever header byte 0 points, and
// a data section of frames (points as x, y, z, residual word; then analog samples).
#include <fcntl.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <bit>
#include <cerrno>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <limits>
#include <map>
#include <sstream>

#include "core/error.h"
#include "replay/c3d.h"
#include "replay/utf8.h"

namespace mofrag::replay {

namespace {

enum class Proc { Intel, Dec, Mips };

constexpr std::size_t kBlock = 512;

/// One parameter record, values decoded to host numbers.
struct Param {
    std::string group, name;
    int type = 0;               // -1 char, 1 byte, 2 int16, 4 float
    std::vector<int> dims;
    std::vector<double> nums;   // type 1, 2, 4 (int16 kept signed)
    std::string chars;          // type -1
    std::int64_t offset = 0;    // byte of the record in the file

    /// Number of columns of a character array: dims[0] (whole string for 0/1 dims).
    std::vector<std::string> strings() const {
        std::vector<std::string> out;
        if (type != -1) return out;
        if (dims.size() <= 1) {
            out.push_back(trim(chars));
            return out;
        }
        const std::size_t len = static_cast<std::size_t>(dims[0]);
        if (len == 0) return out;
        for (std::size_t p = 0; p + len <= chars.size(); p += len) out.push_back(trim(chars.substr(p, len)));
        return out;
    }
    static std::string trim(std::string s) {
        while (!s.empty() && (s.back() == ' ' || s.back() == '\0' || s.back() == '\t' ||
                              s.back() == '\r' || s.back() == '\n'))
            s.pop_back();
        std::size_t b = 0;
        while (b < s.size() && (s[b] == ' ' || s[b] == '\0')) ++b;
        return s.substr(b);
    }
    std::optional<double> number(std::size_t i = 0) const {
        if (i < nums.size()) return nums[i];
        return std::nullopt;
    }
    /// Integer parameters (type 2) that are counts are read as unsigned 16-bit. A count
    /// that is not a whole-number-sized value in [0, 2^31) (a float parameter can hold
    /// anything) is no count: std::nullopt, so every cast of it to an integer is defined.
    std::optional<double> count(std::size_t i = 0) const {
        if (i >= nums.size()) return std::nullopt;
        double v = nums[i];
        if (type == 2 && v < 0) v += 65536.0;
        if (type == 1 && v < 0) v += 256.0;
        if (!(v >= 0 && v < 2147483648.0)) return std::nullopt;
        return v;
    }
};

/// The header block's words (C3D guide, "The header section").
struct Header {
    std::size_t pblock = 0;      // 1-based block of the parameter section
    std::size_t pstart = 0;      // its byte offset
    int points = 0;              // word 2
    int analog_per_frame = 0;    // word 3: analog words per point frame
    int first = 0, last = 0;     // words 4, 5
    float scale = 0;             // words 7-8; negative: float storage
    int data_block = 0;          // word 9
    int ratio = 0;               // word 10
    float rate = 0;              // words 11-12
};

/// Where the frames are and how they are stored, once the parameters have had their say.
struct DataLayout {
    int points = 0;
    double scale = 0;            // POINT:SCALE, else the header's
    bool is_float = false;
    double rate = 0;             // Hz; 0 when unknown
    int data_block = 0;
    std::int64_t first_frame = 1;
    std::int64_t frames = 0;
    int ratio = 0, channels = 0;
    std::size_t word = 2, frame_bytes = 0, data_off = 0;
    int estimated_residual = -1;  // MOFRAG:ESTIMATED_RESIDUAL: valid points with it are filled; -1 = none
};

class Reader {
public:
    Reader(const unsigned char* bytes, std::size_t size, const std::filesystem::path& name,
           const C3dReadOptions& options, C3dInfo* info)
        : b_(bytes), n_(size), name_(name), opt_(options), info_(info) {}
    /// Called with the end of the bytes already decoded, so a mapped file can drop them.
    std::function<void(std::size_t)> release;

    /// The whole file. Warnings (with no `warn` callback) go to stderr once the read has
    /// succeeded: a file that fails to read gives its one error line, not the warnings before it.
    Take read() {
        Take t = read_all();
        for (const std::string& w : pending_warnings_) std::fprintf(stderr, "mofrag: warning: %s\n", w.c_str());
        pending_warnings_.clear();
        return t;
    }

private:
    Take read_all();
    std::vector<std::string> pending_warnings_;
    const unsigned char* b_;
    std::size_t n_;
    std::filesystem::path name_;
    const C3dReadOptions& opt_;
    C3dInfo* info_;
    Proc proc_ = Proc::Intel;
    std::vector<Param> params_;
    std::map<int, std::string> group_names_;
    std::vector<std::string> group_order_;
    int header_events_ = 0;
    bool has_units_ = false;
    std::int64_t zero_samples_ = 0;
    std::vector<std::string> stored_labels_;

    [[noreturn]] void fail(std::int64_t offset, const std::string& what) const {
        throw FormatError(name_, offset, what);
    }
    /// A problem that lenient mode survives: throws when strict, else one warning line.
    void problem(std::int64_t offset, const std::string& what) {
        if (opt_.strict) fail(offset, what);
        warning(offset, what);
    }
    /// A remark on a file that breaks no rule: a warning line in both modes.
    void warning(std::int64_t offset, const std::string& what) {
        std::string line = name_.string();
        if (offset >= 0) line += ": byte " + std::to_string(offset);
        line += ": " + what;
        if (info_) info_->warnings.push_back(line);
        if (opt_.warn)
            opt_.warn(line);
        else
            pending_warnings_.push_back(std::move(line));
    }

    std::uint16_t u16(std::size_t at) const {
        if (proc_ == Proc::Mips) return static_cast<std::uint16_t>((b_[at] << 8) | b_[at + 1]);
        return static_cast<std::uint16_t>(b_[at] | (b_[at + 1] << 8));
    }
    std::int16_t i16(std::size_t at) const { return static_cast<std::int16_t>(u16(at)); }
    float f32(std::size_t at) const { return decode_float(b_ + at, proc_); }

public:
    static float decode_float(const unsigned char* p, Proc proc) {
        std::uint32_t bits = 0;
        if (proc == Proc::Mips) {
            bits = (std::uint32_t{p[0]} << 24) | (std::uint32_t{p[1]} << 16) | (std::uint32_t{p[2]} << 8) | p[3];
        } else if (proc == Proc::Intel) {
            bits = (std::uint32_t{p[3]} << 24) | (std::uint32_t{p[2]} << 16) | (std::uint32_t{p[1]} << 8) | p[0];
        } else {
            // VAX F-float: two little-endian 16-bit words, the first holding sign, an 8-bit
            // exponent (bias 128) and the high fraction bits, with a hidden 0.1 mantissa.
            // Word-swapped it reads as an IEEE pattern worth 4 times the value.
            const std::uint32_t w0 = p[0] | (std::uint32_t{p[1]} << 8);
            const std::uint32_t w1 = p[2] | (std::uint32_t{p[3]} << 8);
            bits = (w0 << 16) | w1;
            const std::uint32_t e = (bits >> 23) & 0xffu;
            if (e == 0) return 0.0f;  // zero (sign set would be a reserved operand)
            const double m = 1.0 + static_cast<double>(bits & 0x7fffffu) / 8388608.0;
            const double v = std::ldexp(m, static_cast<int>(e) - 129);
            return static_cast<float>((bits >> 31) ? -v : v);
        }
        float f;
        std::memcpy(&f, &bits, 4);
        return f;
    }

private:
    // Stages of read(), in file order.
    Header read_header();
    std::size_t parameter_end(const Header& h);
    void parse_parameters(std::size_t start, std::size_t declared_end, std::size_t hard_end);
    bool record_fits(std::size_t pos, std::size_t end) const;
    std::size_t parse_record(std::size_t pos, std::size_t end, std::vector<std::pair<int, std::size_t>>& pending);
    bool decode_values(Param& p, std::size_t body, std::size_t record_end, std::size_t end, std::size_t* resume);
    bool plausible_record(std::size_t pos, std::size_t end) const;
    void resolve_groups(const std::vector<std::pair<int, std::size_t>>& pending);
    DataLayout point_format(const Header& h, Take& take);
    void frame_range(const Header& h, DataLayout& d, Take& take);
    void analog_layout(const Header& h, DataLayout& d);
    void bound_data_section(const Header& h, DataLayout& d);
    void read_labels(const DataLayout& d, Take& take);
    void read_timecode(double rate, Take& take);
    void read_events(const DataLayout& d, Take& take);
    void read_metadata(Take& take);
    std::optional<AnalogData> analog_parameters(const DataLayout& d, bool* analog_unsigned);
    void read_frames(const DataLayout& d, Take& take, std::optional<AnalogData>& analog, bool analog_unsigned);
    void read_points(const DataLayout& d, std::size_t base, MarkerFrame& mf);
    void fill_info(const Header& h, const DataLayout& d, const Take& take);

    const Param* find(const std::string& group, const std::string& name) const {
        for (const auto& p : params_)
            if (p.group == group && p.name == name) return &p;
        return nullptr;
    }
    std::vector<std::string> labels_of(const std::string& group, const std::string& base, std::size_t want);
    std::vector<std::string> text_of(const Param& p);
};

std::string upper(std::string s) {
    for (auto& c : s) c = static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
    return s;
}

/// Records follow their next-record offsets up to `declared_end`, the block count the
/// section declares. Writers have been seen to declare too few blocks while the chain goes
/// on (the labels in the last blocks): a chain that continues past the declared end with
/// plausible records is read on, as far as `hard_end` (the data section or the file's end),
/// with a warning.
void Reader::parse_parameters(std::size_t start, std::size_t declared_end, std::size_t hard_end) {
    std::size_t pos = start + 4;
    std::size_t end = declared_end;
    std::vector<std::pair<int, std::size_t>> pending;  // (group id, index in params_)
    for (;;) {
        if (pos + 2 > end || !record_fits(pos, end)) {
            if (end < hard_end && pos + 2 <= hard_end && plausible_record(pos, hard_end) && b_[pos] != 0 &&
                b_[pos + 1] != 0) {
                warning(static_cast<std::int64_t>(start + 2),
                        "parameters continue past the " + std::to_string((declared_end - start) / kBlock) +
                            " blocks the parameter section declares; reading them to " +
                            (hard_end == n_ ? std::string("the end of the file") : std::string("the data section")));
                end = hard_end;
                continue;
            }
            if (pos + 2 > end) break;
        }
        pos = parse_record(pos, end, pending);
        if (pos == 0) break;
    }
    resolve_groups(pending);
}

/// True if the record at `pos` (name, offset and the data its dimensions declare) lies
/// before `end`, or `pos` is the end of the list.
bool Reader::record_fits(std::size_t pos, std::size_t end) const {
    if (pos + 2 > end) return false;
    const int nlen = static_cast<std::int8_t>(b_[pos]);
    const int gid = static_cast<std::int8_t>(b_[pos + 1]);
    if (nlen == 0 || gid == 0) return true;
    const std::size_t off_at = pos + 2 + static_cast<std::size_t>(std::abs(nlen));
    if (off_at + 2 > end) return false;
    if (gid < 0) return true;
    const std::size_t body = off_at + 2;
    if (body + 2 > end) return false;
    const int type = static_cast<std::int8_t>(b_[body]);
    const std::size_t nd = b_[body + 1];
    if (body + 2 + nd > end) return false;
    std::uint64_t count = 1;
    for (std::size_t d = 0; d < nd; ++d) count *= b_[body + 2 + d];
    return body + 2 + nd + count * static_cast<std::uint64_t>(std::abs(type)) <= end;
}

/// One group or parameter record at `pos`; returns the position of the next record, or 0
/// at the end of the list (or where the rest cannot be trusted).
std::size_t Reader::parse_record(std::size_t pos, std::size_t end, std::vector<std::pair<int, std::size_t>>& pending) {
    const int nlen = static_cast<std::int8_t>(b_[pos]);
    const int gid = static_cast<std::int8_t>(b_[pos + 1]);
    if (nlen == 0 || gid == 0) return 0;  // end of the parameter list
    const std::size_t len = static_cast<std::size_t>(std::abs(nlen));
    const std::size_t off_at = pos + 2 + len;
    if (off_at + 2 > end) {
        problem(static_cast<std::int64_t>(pos), "parameter record runs past the parameter section");
        return 0;
    }
    std::string name(reinterpret_cast<const char*>(b_ + pos + 2), len);
    bool printable = true;
    for (char c : name)
        if (static_cast<unsigned char>(c) < 0x20 || static_cast<unsigned char>(c) > 0x7e) printable = false;
    const std::size_t next = u16(off_at);  // offset from the offset field; forward only
    const std::size_t record_end = next == 0 ? end : std::min(end, off_at + next);
    const std::size_t body = off_at + 2;
    if (!printable) {
        problem(static_cast<std::int64_t>(pos), "parameter record with an unreadable name; rest of the section ignored");
        return 0;
    }
    name = upper(Param::trim(name));
    if (gid < 0) {
        if (group_names_.count(-gid) && group_names_[-gid] != name)
            problem(static_cast<std::int64_t>(pos), "group id " + std::to_string(-gid) + " used by both " +
                                                        group_names_[-gid] + " and " + name);
        else if (!group_names_.count(-gid))
            group_order_.push_back(name);
        group_names_[-gid] = name;
    } else {
        Param p;
        p.name = name;
        p.offset = static_cast<std::int64_t>(pos);
        std::size_t resume = 0;
        if (body + 2 > record_end) {
            problem(static_cast<std::int64_t>(pos), "parameter " + name + " record too short");
        } else if (decode_values(p, body, record_end, end, &resume)) {
            pending.emplace_back(gid, params_.size());
            params_.push_back(std::move(p));
        }
        if (resume != 0) return resume;
    }
    if (next == 0) return 0;
    return off_at + next;
}

/// True if a group or parameter record (or the end of the list) can start at `pos`.
bool Reader::plausible_record(std::size_t pos, std::size_t end) const {
    if (pos + 2 > end) return false;
    const int nlen = static_cast<std::int8_t>(b_[pos]);
    const int gid = static_cast<std::int8_t>(b_[pos + 1]);
    if (nlen == 0 || gid == 0) return true;
    const std::size_t len = static_cast<std::size_t>(std::abs(nlen));
    if (pos + 2 + len + 2 > end) return false;
    for (std::size_t k = 0; k < len; ++k)
        if (b_[pos + 2 + k] < 0x20 || b_[pos + 2 + k] > 0x7e) return false;
    return true;
}

/// Type, dimensions and values of a parameter whose record body starts at `body`. A
/// character parameter whose data runs past its record but not past the section is read
/// whole when the bytes after it look like the next record: writers have been seen to get
/// the next-record offset wrong for long label lists while the dimensions are right.
/// `resume` is then set to where the next record starts (else left alone).
bool Reader::decode_values(Param& p, std::size_t body, std::size_t record_end, std::size_t end, std::size_t* resume) {
    p.type = static_cast<std::int8_t>(b_[body]);
    const std::size_t nd = b_[body + 1];
    if (p.type != -1 && p.type != 1 && p.type != 2 && p.type != 4) {
        problem(static_cast<std::int64_t>(body), "parameter " + p.name + " has unknown type " + std::to_string(p.type));
        return false;
    }
    if (body + 2 + nd > record_end) {
        problem(static_cast<std::int64_t>(body), "parameter " + p.name + " dimensions run past its record");
        return false;
    }
    std::uint64_t count = 1;
    for (std::size_t d = 0; d < nd; ++d) {
        p.dims.push_back(b_[body + 2 + d]);
        count *= b_[body + 2 + d];
    }
    const std::size_t esize = static_cast<std::size_t>(std::abs(p.type));
    const std::uint64_t size = count * esize;
    const std::size_t data = body + 2 + nd;
    const std::uint64_t avail = record_end - data;
    if (size > avail) {
        const std::string what = "parameter " + p.name + " holds " + std::to_string(size) +
                                 " bytes of data but its record has " + std::to_string(avail);
        const std::size_t after = data + static_cast<std::size_t>(std::min<std::uint64_t>(size, end - data));
        std::size_t next = 0;
        if (p.type == -1 && size <= end - data) {
            // Description (length byte + text) after the data, or none.
            if (after < end && plausible_record(after + 1 + b_[after], end)) next = after + 1 + b_[after];
            else if (plausible_record(after, end)) next = after;
        }
        if (next != 0) {
            problem(static_cast<std::int64_t>(data), what + "; the next-record offset is too short, reading all " +
                                                         std::to_string(size) + " bytes as the dimensions say");
            *resume = next;
        } else {
            problem(static_cast<std::int64_t>(data), what);
            count = avail / esize;
        }
    }
    if (p.type == -1) {
        p.chars.assign(reinterpret_cast<const char*>(b_ + data), static_cast<std::size_t>(count));
        return true;
    }
    p.nums.reserve(static_cast<std::size_t>(count));
    for (std::size_t k = 0; k < count; ++k) {
        const std::size_t at = data + k * esize;
        if (p.type == 1)
            p.nums.push_back(static_cast<std::int8_t>(b_[at]));
        else if (p.type == 2)
            p.nums.push_back(i16(at));
        else
            p.nums.push_back(f32(at));
    }
    // The description (length byte + text) follows the data inside the record; some
    // writers leave it out, which is harmless.
    return true;
}

void Reader::resolve_groups(const std::vector<std::pair<int, std::size_t>>& pending) {
    for (const auto& [gid, i] : pending) {
        auto it = group_names_.find(gid);
        if (it == group_names_.end()) {
            problem(params_[i].offset, "parameter " + params_[i].name + " belongs to missing group " + std::to_string(gid));
            params_[i].group = std::string("GROUP") + std::to_string(gid);
        } else {
            params_[i].group = it->second;
        }
    }
}

std::vector<std::string> Reader::labels_of(const std::string& group, const std::string& base, std::size_t want) {
    std::vector<std::string> out;
    for (int k = 1; k < 1000 && out.size() < want; ++k) {
        const Param* p = find(group, k == 1 ? base : base + std::to_string(k));
        if (!p) break;
        for (auto& s : text_of(*p)) out.push_back(s);
    }
    if (out.size() > want) out.resize(want);
    return out;
}

/// The strings of a character parameter as UTF-8 (Latin-1 when they are not, with a warning).
std::vector<std::string> Reader::text_of(const Param& p) {
    std::vector<std::string> out = p.strings();
    bool recoded = false;
    for (auto& s : out) {
        bool r = false;
        s = utf8_or_latin1(s, &r);
        recoded = recoded || r;
    }
    if (recoded) warning(p.offset, p.group + ":" + p.name + " is not UTF-8 text; read as Latin-1");
    return out;
}

Header Reader::read_header() {
    if (n_ == 0) fail(-1, "empty file");
    if (n_ < kBlock) fail(static_cast<std::int64_t>(n_), "file too short for a C3D header (" + std::to_string(n_) + " bytes)");
    if (b_[1] != 0x50) fail(1, "not a C3D file (byte 1 is " + std::to_string(b_[1]) + ", expected 80)");
    Header h;
    h.pblock = b_[0];
    if (h.pblock == 0) fail(0, "parameter block number is 0");
    h.pstart = (h.pblock - 1) * kBlock;
    if (h.pstart + 4 > n_) fail(0, "parameter section at block " + std::to_string(h.pblock) + " lies beyond the end of the file");
    // The processor byte lives in the parameter section but decides how the header reads.
    const int proc_byte = b_[h.pstart + 3];
    if (proc_byte == 84)
        proc_ = Proc::Intel;
    else if (proc_byte == 85)
        proc_ = Proc::Dec;
    else if (proc_byte == 86)
        proc_ = Proc::Mips;
    else {
        problem(static_cast<std::int64_t>(h.pstart + 3), "unknown processor type " + std::to_string(proc_byte) + ", assuming Intel");
        proc_ = Proc::Intel;
    }
    h.points = u16(2);
    h.analog_per_frame = u16(4);
    h.first = u16(6);
    h.last = u16(8);
    h.scale = f32(12);
    h.data_block = u16(16);
    h.ratio = u16(18);
    h.rate = f32(20);
    return h;
}

/// End of the parameter section: its declared block count, bounded by the file and by a
/// data section that starts inside it.
std::size_t Reader::parameter_end(const Header& h) {
    const std::size_t pblocks = b_[h.pstart + 2];
    std::size_t pend = pblocks > 0 ? h.pstart + pblocks * kBlock : n_;
    if (pend > n_) {
        problem(static_cast<std::int64_t>(h.pstart + 2), "parameter section claims " + std::to_string(pblocks) +
                                                             " blocks, beyond the end of the file");
        pend = n_;
    }
    const std::size_t data_start = (static_cast<std::size_t>(h.data_block) - 1) * kBlock;
    if (h.data_block > static_cast<int>(h.pblock) && data_start < pend) pend = data_start;
    if (pblocks == 0) pend = h.data_block > static_cast<int>(h.pblock) ? std::min(n_, data_start) : n_;
    return pend;
}

/// Point count, storage, scale, rate, units and data start: header values checked against
/// the POINT group.
DataLayout Reader::point_format(const Header& h, Take& take) {
    DataLayout d;
    d.points = h.points;
    if (const Param* p = find("POINT", "USED"); p && p->count()) {
        const int used = static_cast<int>(*p->count());
        if (used != h.points)
            problem(p->offset, "POINT:USED is " + std::to_string(used) + " but the header says " +
                                   std::to_string(h.points) + " points; using the header");
    }
    d.scale = h.scale;
    if (const Param* p = find("POINT", "SCALE"); p && p->number()) {
        const double ps = *p->number();
        if ((ps < 0) != (h.scale < 0))
            problem(p->offset, "POINT:SCALE and the header scale disagree in sign; the header decides the storage");
        else if (std::isfinite(ps) && ps != 0)
            d.scale = ps;
    }
    if (!std::isfinite(d.scale)) {
        problem(12, "header scale factor is not finite; assuming float storage");
        d.scale = -1;
    }
    d.is_float = h.scale < 0 || !std::isfinite(h.scale);
    take.metadata["c3d.storage"] = d.is_float ? "float" : "integer";
    {
        char buf[64];
        std::snprintf(buf, sizeof buf, "%.9g", d.scale);
        take.metadata["c3d.point_scale"] = buf;
    }
    if (const Param* p = find("MOFRAG", "ESTIMATED_RESIDUAL"); p && p->count() && *p->count() >= 0 && *p->count() < 256)
        d.estimated_residual = static_cast<int>(*p->count());
    d.rate = h.rate;
    if (const Param* p = find("POINT", "RATE"); p && p->number() && std::isfinite(*p->number()) && *p->number() > 0)
        d.rate = *p->number();
    if (!std::isfinite(d.rate) || d.rate <= 0) {
        problem(20, "no usable point rate");
        d.rate = 0;
    }
    take.rate_hz = d.rate;
    if (const Param* p = find("POINT", "UNITS")) {
        has_units_ = true;
        auto s = text_of(*p);
        if (!s.empty() && !s[0].empty()) take.units = s[0];
    } else if (d.points > 0) {
        warning(-1, "no POINT:UNITS; positions taken as " + take.units);
    }
    d.data_block = h.data_block;
    if (const Param* p = find("POINT", "DATA_START"); p && p->count()) {
        const int ds = static_cast<int>(*p->count());
        if (d.data_block == 0) {
            d.data_block = ds;
        } else if (ds != d.data_block) {
            problem(p->offset, "POINT:DATA_START is " + std::to_string(ds) + " but the header says " +
                                   std::to_string(d.data_block) + "; using the header");
        }
    }
    if (d.data_block == 0) fail(16, "no data start block");
    return d;
}

/// Frame count and first frame: the parameters carry counts the 16-bit header cannot.
void Reader::frame_range(const Header& h, DataLayout& d, Take& take) {
    d.frames = h.last >= h.first ? h.last - h.first + 1 : 0;
    if (h.last < h.first && h.points + h.analog_per_frame > 0)
        problem(6, "header frame range " + std::to_string(h.first) + ".." + std::to_string(h.last) + " is empty");
    d.first_frame = h.first;
    std::optional<std::int64_t> trial_first, trial_last;
    if (const Param* s = find("TRIAL", "ACTUAL_START_FIELD"), *e = find("TRIAL", "ACTUAL_END_FIELD");
        s && e && s->count(0) && s->count(1) && e->count(0) && e->count(1)) {
        trial_first = static_cast<std::int64_t>(*s->count(0)) + 65536 * static_cast<std::int64_t>(*s->count(1));
        trial_last = static_cast<std::int64_t>(*e->count(0)) + 65536 * static_cast<std::int64_t>(*e->count(1));
    }
    const Param* long_frames = find("POINT", "LONG_FRAMES");
    const Param* point_frames = find("POINT", "FRAMES");
    // Frame counts beyond 2^53 cannot be whole frames of any file; the bound keeps the casts defined.
    constexpr double kMaxFrames = 9.0e15;
    if (long_frames && long_frames->number() && *long_frames->number() >= 0 && *long_frames->number() < kMaxFrames) {
        d.frames = static_cast<std::int64_t>(*long_frames->number());
    } else if (point_frames && point_frames->type == 4 && point_frames->number() &&
               *point_frames->number() >= 0 && *point_frames->number() < kMaxFrames) {
        d.frames = static_cast<std::int64_t>(*point_frames->number());
    } else if (trial_first && trial_last && *trial_last >= *trial_first && *trial_last - *trial_first + 1 > 65535) {
        d.frames = *trial_last - *trial_first + 1;
    } else if (point_frames && point_frames->count() && d.frames >= 65535) {
        d.frames = std::max<std::int64_t>(d.frames, static_cast<std::int64_t>(*point_frames->count()));
    }
    if (trial_first && *trial_first >= 1 && std::min<std::int64_t>(*trial_first, 65535) == h.first)
        d.first_frame = *trial_first;
    take.first_frame = d.first_frame;
}

void Reader::analog_layout(const Header& h, DataLayout& d) {
    d.ratio = h.ratio;
    d.channels = 0;
    if (h.analog_per_frame <= 0) return;
    if (d.ratio <= 0) {
        problem(18, "analog samples per frame is 0 while the header stores analog data; assuming 1");
        d.ratio = 1;
    }
    if (h.analog_per_frame % d.ratio != 0)
        problem(4, "analog word count " + std::to_string(h.analog_per_frame) + " is not a multiple of the ratio " +
                       std::to_string(d.ratio));
    d.channels = h.analog_per_frame / d.ratio;
    const Param* used = find("ANALOG", "USED");
    if (!used || !used->count() || static_cast<int>(*used->count()) == d.channels) return;
    const int u = static_cast<int>(*used->count());
    // The header's samples-per-frame word has been seen wrong while ANALOG:USED and
    // ANALOG:RATE are right: the header's analog words split into USED channels at the
    // rate's ratio. Then the file is read as its parameters describe it.
    const Param* arate = find("ANALOG", "RATE");
    const Param* point_rate = find("POINT", "RATE");
    const double prate = point_rate && point_rate->number() ? *point_rate->number() : static_cast<double>(h.rate);
    if (u > 0 && h.analog_per_frame % u == 0) {
        const int r = h.analog_per_frame / u;
        const bool rate_agrees = arate && arate->number() && std::isfinite(prate) && prate > 0 &&
                                 std::abs(*arate->number() / prate - r) < 1e-3 * r;
        if (rate_agrees) {
            problem(18, "header says " + std::to_string(d.ratio) + " analog samples per frame (" +
                            std::to_string(d.channels) + " channels), ANALOG:USED and ANALOG:RATE say " +
                            std::to_string(u) + " channels at " + std::to_string(r) + "; reading " + std::to_string(u));
            d.ratio = r;
            d.channels = u;
            return;
        }
    }
    problem(used->offset, "ANALOG:USED is " + std::to_string(u) + " but the header stores " +
                              std::to_string(d.channels) + " channels");
}

/// Frame size and data offset; the frame count is cut to the whole frames the file holds.
void Reader::bound_data_section(const Header& h, DataLayout& d) {
    d.word = d.is_float ? 4 : 2;
    const std::size_t frame_words = static_cast<std::size_t>(d.points) * 4 + static_cast<std::size_t>(h.analog_per_frame);
    d.frame_bytes = frame_words * d.word;
    d.data_off = (static_cast<std::size_t>(d.data_block) - 1) * kBlock;
    if (d.data_off > n_ || (d.data_off == n_ && d.frames > 0 && d.frame_bytes > 0))
        fail(16, "data section at block " + std::to_string(d.data_block) + " lies beyond the end of the file");
    if (d.data_off < h.pstart + 4 && d.frame_bytes > 0 && d.frames > 0)
        problem(16, "data section at block " + std::to_string(d.data_block) + " overlaps the header or parameters");
    const std::size_t avail = n_ - std::min(n_, d.data_off);
    // Frames without stored words still cost memory: bound them by the file's blocks.
    const std::int64_t whole = d.frame_bytes > 0 ? static_cast<std::int64_t>(avail / d.frame_bytes)
                                                 : static_cast<std::int64_t>(n_ / kBlock);
    if (d.frames > whole) {
        problem(static_cast<std::int64_t>(d.data_off), "file holds " + std::to_string(whole) +
                                                           " whole frames, its header and parameters say " +
                                                           std::to_string(d.frames));
        d.frames = whole;
    }
    if (d.frames < 0) d.frames = 0;
}

/// Labels (POINT:LABELS, LABELS2, …), made unique, and descriptions.
void Reader::read_labels(const DataLayout& d, Take& take) {
    const auto points = static_cast<std::size_t>(d.points);
    std::vector<std::string> labels = labels_of("POINT", "LABELS", points);
    std::vector<std::string> descs = labels_of("POINT", "DESCRIPTIONS", points);
    if (points > 0 && labels.size() < points)
        problem(-1, "POINT:LABELS has " + std::to_string(labels.size()) + " entries for " + std::to_string(points) +
                        " points; naming the rest");
    stored_labels_ = labels;
    std::vector<MarkerInfo> markers;
    std::map<std::string, int> seen;
    for (std::size_t i = 0; i < points; ++i) {
        std::string l = i < labels.size() ? labels[i] : std::string();
        if (l.empty()) l = "POINT" + std::to_string(i + 1);
        std::string unique = l;
        for (int k = 2; seen.count(unique); ++k) unique = l + "_" + std::to_string(k);
        if (unique != l) problem(-1, "point label " + l + " repeats; renamed " + unique);
        seen[unique] = static_cast<int>(i);
        markers.push_back({unique, MarkerGroup::Other, std::nullopt});
        if (i < descs.size() && !descs[i].empty()) take.metadata["c3d.description." + unique] = descs[i];
    }
    take.layout = MarkerLayout(std::move(markers));
}

/// TIMECODE:STANDARD names the timecode rate; without it the capture rate and the
/// subframes per frame tell it.
TimecodeStandard timecode_standard(const std::vector<std::string>& standard, double rate, int subframes) {
    const std::string st = standard.empty() ? "" : upper(standard[0]);
    if (st.find("PAL") != std::string::npos) return TimecodeStandard::PAL;
    if (st.find("NTSCFILM") != std::string::npos) return TimecodeStandard::NTSCFilm;
    if (st.find("NTSC") != std::string::npos) return TimecodeStandard::NTSC;
    if (st.find("FILM") != std::string::npos) return TimecodeStandard::Film;
    if (st.find("ATSC") != std::string::npos) return TimecodeStandard::ATSC;
    if (rate <= 0) return TimecodeStandard::None;
    const double tcr = rate / subframes;
    if (std::abs(tcr - 25) < 0.01) return TimecodeStandard::PAL;
    if (std::abs(tcr - 24) < 0.01) return TimecodeStandard::Film;
    if (std::abs(tcr - 30) < 0.01) return TimecodeStandard::ATSC;
    if (std::abs(tcr - 29.97) < 0.01) return TimecodeStandard::NTSC;
    return TimecodeStandard::None;
}

/// Timecode of the first frame (Vicon TIMECODE group).
void Reader::read_timecode(double rate, Take& take) {
    if (group_names_.empty() || std::find(group_order_.begin(), group_order_.end(), "TIMECODE") == group_order_.end())
        return;
    Timecode tc;
    if (const Param* p = find("TIMECODE", "SUBFRAMESPERFRAME"); p && p->count() && *p->count() >= 1 && *p->count() <= 1000)
        tc.subframes_per_frame = static_cast<int>(*p->count());
    const Param* standard = find("TIMECODE", "STANDARD");
    tc.standard = timecode_standard(standard ? standard->strings() : std::vector<std::string>{}, rate, tc.subframes_per_frame);
    if (const Param* p = find("TIMECODE", "DROP_FRAMES"); p && p->number() && *p->number() != 0)
        tc.standard = TimecodeStandard::NTSCDrop;
    if (const Param* p = find("TIMECODE", "FIELD_NUMBERS"); p && p->number()) tc.field_flag = *p->number() != 0;
    if (const Param* p = find("TIMECODE", "USER_BITS"); p && p->count(0) && p->count(1))
        tc.user_bits = static_cast<std::uint32_t>(*p->count(0)) | (static_cast<std::uint32_t>(*p->count(1)) << 16);
    bool have = false;
    for (const char* key : {"FIRST_FRAME", "TIMECODE", "FIRST_FIELD"}) {
        const Param* p = find("TIMECODE", key);
        if (!p || have) continue;
        if (p->type == -1) {
            auto s = p->strings();
            if (!s.empty())
                if (auto t = parse_timecode(s[0], tc.standard)) {
                    tc.hours = t->hours, tc.minutes = t->minutes, tc.seconds = t->seconds, tc.frames = t->frames;
                    if (s[0].find(';') != std::string::npos) tc.standard = TimecodeStandard::NTSCDrop;
                    have = true;
                }
        } else if (p->nums.size() >= 4) {
            // Out-of-range fields become -1, which the check below rejects.
            auto field = [&](std::size_t k) { return p->nums[k] >= 0 && p->nums[k] < 1e6 ? static_cast<int>(p->nums[k]) : -1; };
            tc.hours = field(0), tc.minutes = field(1), tc.seconds = field(2), tc.frames = field(3);
            if (p->nums.size() >= 5) tc.subframe = field(4);
            have = tc.hours >= 0 && tc.hours < 24 && tc.minutes >= 0 && tc.minutes < 60 && tc.seconds >= 0 &&
                   tc.seconds < 60 && tc.frames >= 0 && tc.frames < 60 && tc.subframe >= 0 &&
                   tc.subframe < tc.subframes_per_frame;
            if (!have) problem(p->offset, "TIMECODE:" + std::string(key) + " is not a valid timecode");
        }
    }
    if (have) take.start_timecode = tc;
}

/// Events: EVENT group, else the header table. Times are seconds from frame 1 of the
/// capture; the take counts from its own first frame.
void Reader::read_events(const DataLayout& d, Take& take) {
    const double t0 = d.rate > 0 ? static_cast<double>(d.first_frame - 1) / d.rate : 0.0;
    if (u16(298) == 12345) {
        header_events_ = std::min<int>(u16(300), 18);
        if (u16(300) > 18) problem(300, "header declares " + std::to_string(u16(300)) + " events, at most 18 fit");
    }
    const Param* ev_times = find("EVENT", "TIMES");
    if (!ev_times) {
        for (int i = 0; i < header_events_; ++i) {
            Event e;
            e.label = utf8_or_latin1(Param::trim(std::string(reinterpret_cast<const char*>(b_ + 396 + 4 * i), 4)));
            e.time_s = f32(304 + 4 * static_cast<std::size_t>(i)) - t0;
            if (!std::isfinite(e.time_s)) {
                problem(304 + 4 * i, "header event time is not finite");
                continue;
            }
            take.events.push_back(std::move(e));
        }
        return;
    }
    std::size_t used = ev_times->nums.size() / 2;
    if (const Param* p = find("EVENT", "USED"); p && p->count()) {
        const std::size_t u = static_cast<std::size_t>(*p->count());
        if (u > used) problem(p->offset, "EVENT:USED is " + std::to_string(u) + " but EVENT:TIMES holds " + std::to_string(used));
        used = std::min(used, u);
    }
    auto lab = labels_of("EVENT", "LABELS", used);
    auto ctx = labels_of("EVENT", "CONTEXTS", used);
    auto des = labels_of("EVENT", "DESCRIPTIONS", used);
    for (std::size_t i = 0; i < used; ++i) {
        Event e;
        e.label = i < lab.size() ? lab[i] : "";
        e.context = i < ctx.size() ? ctx[i] : "";
        e.description = i < des.size() ? des[i] : "";
        e.time_s = ev_times->nums[2 * i] * 60.0 + ev_times->nums[2 * i + 1] - t0;
        take.events.push_back(std::move(e));
    }
}

void Reader::read_metadata(Take& take) {
    for (const char* k : {"COMPANY", "SOFTWARE", "VERSION_LABEL"})
        if (const Param* p = find("MANUFACTURER", k); p && p->type == -1 && !p->strings().empty())
            take.metadata[std::string("c3d.MANUFACTURER:") + k] = text_of(*p)[0];
    if (const Param* p = find("SUBJECTS", "NAMES"); p && p->type == -1 && !p->strings().empty())
        take.metadata["subject"] = text_of(*p)[0];
}

/// Analog channel parameters; the samples matrix is sized for the frames to come.
std::optional<AnalogData> Reader::analog_parameters(const DataLayout& d, bool* analog_unsigned) {
    *analog_unsigned = false;
    if (d.channels <= 0 || !opt_.read_analog) return std::nullopt;
    const auto channels = static_cast<std::size_t>(d.channels);
    AnalogData a;
    a.rate_hz = d.rate * d.ratio;
    if (const Param* p = find("ANALOG", "RATE"); p && p->number() && *p->number() > 0 && std::isfinite(*p->number()))
        a.rate_hz = *p->number();
    a.labels = labels_of("ANALOG", "LABELS", channels);
    for (std::size_t c = a.labels.size(); c < channels; ++c) a.labels.push_back("A" + std::to_string(c + 1));
    a.units = labels_of("ANALOG", "UNITS", channels);
    a.units.resize(channels);
    a.scale.assign(channels, 1.0);
    a.offset.assign(channels, 0.0);
    if (const Param* p = find("ANALOG", "SCALE")) {
        if (p->nums.size() < channels)
            problem(p->offset, "ANALOG:SCALE has " + std::to_string(p->nums.size()) + " entries for " +
                                   std::to_string(channels) + " channels");
        for (std::size_t c = 0; c < a.scale.size() && c < p->nums.size(); ++c) a.scale[c] = p->nums[c];
    }
    if (const Param* p = find("ANALOG", "FORMAT"); p && p->type == -1 && !p->strings().empty())
        *analog_unsigned = upper(p->strings()[0]) == "UNSIGNED";
    if (const Param* p = find("ANALOG", "OFFSET")) {
        if (p->nums.size() < channels)
            problem(p->offset, "ANALOG:OFFSET has " + std::to_string(p->nums.size()) + " entries for " +
                                   std::to_string(channels) + " channels");
        for (std::size_t c = 0; c < a.offset.size() && c < p->nums.size(); ++c)
            a.offset[c] = *analog_unsigned ? p->count(c).value_or(p->nums[c]) : p->nums[c];
    }
    if (const Param* p = find("ANALOG", "GEN_SCALE"); p && p->number() && std::isfinite(*p->number()))
        a.gen_scale = *p->number();
    a.samples.resize(static_cast<Eigen::Index>(d.frames) * d.ratio, d.channels);
    return a;
}

/// The points of one frame starting at byte `base`.
/// Validity is the residual word's sign (C3D guide: a negative residual marks an invalid
/// point). A sample at exactly (0, 0, 0) with a valid residual is how many writers store an
/// occluded marker; C3dReadOptions::zeros says what it is.
void Reader::read_points(const DataLayout& d, std::size_t base, MarkerFrame& mf) {
    const bool native_float = proc_ == Proc::Intel && std::endian::native == std::endian::little;
    const float fscale = static_cast<float>(std::abs(d.scale));
    for (int i = 0; i < d.points; ++i) {
        const std::size_t at = base + static_cast<std::size_t>(i) * 4 * d.word;
        double x, y, z;
        int w;
        bool bad = false;
        if (d.is_float) {
            float v[4];
            if (native_float) {
                std::memcpy(v, b_ + at, sizeof v);
            } else {
                for (std::size_t k = 0; k < 4; ++k) v[k] = f32(at + 4 * k);
            }
            x = v[0], y = v[1], z = v[2];
            const float r = v[3];
            // The float holds the 16-bit residual word; writers that stored it unsigned
            // leave 65535.0 for -1, so the low 16 bits are read back as a signed word. Past
            // 16 bits only the sign is meaningful: valid, residual unknown (0).
            if (std::isnan(r) || r < 0) {
                bad = true;
                w = -1;
            } else if (r < 65536.f) {
                w = static_cast<std::int16_t>(static_cast<std::uint16_t>(static_cast<int>(r)));
                bad = w < 0;
            } else {
                w = 0;
            }
        } else {
            x = i16(at) * d.scale, y = i16(at + 2) * d.scale, z = i16(at + 4) * d.scale;
            w = i16(at + 6);
            bad = w < 0;
        }
        mf.P(i, 0) = x, mf.P(i, 1) = y, mf.P(i, 2) = z;
        if (bad) continue;  // stays Occluded, residual 0: the state says it, not a sentinel
        if (x == 0 && y == 0 && z == 0) {
            ++zero_samples_;
            if (opt_.zeros == C3dReadOptions::ZeroSamples::Occluded) continue;
        }
        if (!(std::isfinite(x) && std::isfinite(y) && std::isfinite(z))) continue;
        // A file that says how it marks estimates (MOFRAG:ESTIMATED_RESIDUAL, camera mask
        // empty) gets its filled samples back as filled.
        if (d.estimated_residual >= 0 && w == d.estimated_residual) {
            mf.state[static_cast<std::size_t>(i)] = SampleState::Filled;
            continue;
        }
        mf.residual[i] = static_cast<float>(w & 0xff) * fscale;
        mf.state[static_cast<std::size_t>(i)] = SampleState::Measured;
    }
}

void Reader::read_frames(const DataLayout& d, Take& take, std::optional<AnalogData>& analog, bool analog_unsigned) {
    take.frames.reserve(static_cast<std::size_t>(d.frames));
    for (std::int64_t f = 0; f < d.frames; ++f) {
        const std::size_t base = d.data_off + static_cast<std::size_t>(f) * d.frame_bytes;
        if (release && (f & 1023) == 1023) release(base);
        MarkerFrame& mf = take.frames.emplace_back(d.points);
        mf.index = d.first_frame + f;
        mf.source_time_s = d.rate > 0 ? static_cast<double>(f) / d.rate : 0.0;
        mf.receive_time_s = mf.source_time_s;
        if (take.start_timecode) mf.timecode = advance_timecode(*take.start_timecode, f, d.rate);
        read_points(d, base, mf);
        if (!analog) continue;
        const std::size_t abase = base + static_cast<std::size_t>(d.points) * 4 * d.word;
        for (int s = 0; s < d.ratio; ++s)
            for (int c = 0; c < d.channels; ++c) {
                const std::size_t at = abase + (static_cast<std::size_t>(s) * d.channels + c) * d.word;
                double raw;
                if (d.is_float)
                    raw = f32(at);
                else
                    raw = analog_unsigned ? static_cast<double>(u16(at)) : static_cast<double>(i16(at));
                const std::size_t cc = static_cast<std::size_t>(c);
                analog->samples(static_cast<Eigen::Index>(f) * d.ratio + s, c) =
                    (raw - analog->offset[cc]) * analog->scale[cc] * analog->gen_scale;
            }
    }
}

void Reader::fill_info(const Header& h, const DataLayout& d, const Take& take) {
    if (!info_) return;
    info_->processor = take.metadata.at("c3d.processor");
    info_->float_storage = d.is_float;
    info_->point_scale = d.scale;
    info_->point_count = d.points;
    info_->header_first_frame = h.first;
    info_->header_last_frame = h.last;
    info_->analog_channels = d.channels;
    info_->analog_ratio = d.channels > 0 ? d.ratio : 0;
    info_->parameter_block = static_cast<int>(h.pblock);
    info_->data_block = d.data_block;
    info_->header_event_count = header_events_;
    info_->groups = group_order_;
    info_->labels = stored_labels_;
    info_->has_units = has_units_;
    info_->zero_samples = zero_samples_;
}

Take Reader::read_all() {
    const Header h = read_header();
    {
        const std::size_t declared = parameter_end(h);
        const std::size_t data_start = (static_cast<std::size_t>(h.data_block) - 1) * kBlock;
        const std::size_t hard = h.data_block > static_cast<int>(h.pblock) ? std::min(n_, data_start) : n_;
        parse_parameters(h.pstart, declared, std::max(declared, hard));
    }

    Take take;
    take.metadata["source.format"] = "c3d";
    take.metadata["c3d.processor"] = proc_ == Proc::Intel ? "Intel" : proc_ == Proc::Dec ? "DEC" : "MIPS";
    DataLayout d = point_format(h, take);
    frame_range(h, d, take);
    analog_layout(h, d);
    bound_data_section(h, d);
    read_labels(d, take);
    read_timecode(d.rate, take);
    read_events(d, take);
    read_metadata(take);
    bool analog_unsigned = false;
    std::optional<AnalogData> analog = analog_parameters(d, &analog_unsigned);
    read_frames(d, take, analog, analog_unsigned);
    take.analog = std::move(analog);
    fill_info(h, d, take);
    return take;
}

}  // namespace

Take read_c3d_bytes_info(const std::string& bytes, const std::filesystem::path& name,
                         const C3dReadOptions& options, C3dInfo* info) {
    Reader r(reinterpret_cast<const unsigned char*>(bytes.data()), bytes.size(), name, options, info);
    return r.read();
}

Take read_c3d_bytes(const std::string& bytes, const std::filesystem::path& name, const C3dReadOptions& options) {
    return read_c3d_bytes_info(bytes, name, options, nullptr);
}

Take read_c3d_info(const std::filesystem::path& path, const C3dReadOptions& options, C3dInfo* info) {
    const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
    if (fd < 0) throw IoError(path, std::string("cannot open for reading: ") + std::strerror(errno));
    struct stat st {};
    if (::fstat(fd, &st) == 0 && S_ISREG(st.st_mode) && st.st_size > 0) {
        // Map the file and drop decoded pages as the frames are read, so the peak memory is
        // the Take plus a window of the file rather than both whole.
        const std::size_t size = static_cast<std::size_t>(st.st_size);
        void* map = ::mmap(nullptr, size, PROT_READ, MAP_PRIVATE, fd, 0);
        ::close(fd);
        if (map == MAP_FAILED) throw IoError(path, std::string("cannot map: ") + std::strerror(errno));
        struct Unmap {
            void* p;
            std::size_t n;
            ~Unmap() { ::munmap(p, n); }
        } unmap{map, size};
        ::madvise(map, size, MADV_SEQUENTIAL);
        const auto* bytes = static_cast<const unsigned char*>(map);
        Reader r(bytes, size, path, options, info);
        const std::size_t page = static_cast<std::size_t>(::sysconf(_SC_PAGESIZE));
        std::size_t dropped = 0;
        r.release = [&](std::size_t upto) {
            // Keep the first 256 KiB (header and parameters); drop whole pages behind the reader.
            const std::size_t keep = 256 * 1024;
            if (upto <= keep) return;
            const std::size_t end = (upto - keep) / page * page;
            if (end > dropped + 4 * 1024 * 1024) {
                ::madvise(static_cast<char*>(map) + dropped, end - dropped, MADV_DONTNEED);
                dropped = end;
            }
        };
        return r.read();
    }
    // Not a regular file (or empty): read it as a stream.
    std::string bytes;
    char buf[65536];
    for (;;) {
        const ssize_t got = ::read(fd, buf, sizeof buf);
        if (got < 0) {
            if (errno == EINTR) continue;
            const int e = errno;
            ::close(fd);
            throw IoError(path, std::string("read error: ") + std::strerror(e));
        }
        if (got == 0) break;
        bytes.append(buf, static_cast<std::size_t>(got));
    }
    ::close(fd);
    return read_c3d_bytes_info(bytes, path, options, info);
}

Take read_c3d(const std::filesystem::path& path, const C3dReadOptions& options) {
    return read_c3d_info(path, options, nullptr);
}

}  // namespace mofrag::replay
