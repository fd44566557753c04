#include "replay/pc2.h"

#include <array>
#include <bit>
#include <cstring>

#include "core/error.h"

namespace mofrag::replay {

static_assert(std::endian::native == std::endian::little, "PC2 is little-endian; this build assumes a little-endian host");

namespace {

constexpr char kMagic[12] = {'P', 'O', 'I', 'N', 'T', 'C', 'A', 'C', 'H', 'E', '2', '\0'};
constexpr std::streamoff kHeaderBytes = 32;
constexpr std::streamoff kSamplesOffset = 28;

template <typename T>
void put(char*& p, T v) {
    std::memcpy(p, &v, sizeof v);
    p += sizeof v;
}

template <typename T>
T get(const char* p) {
    T v;
    std::memcpy(&v, p, sizeof v);
    return v;
}

}  // namespace

Pc2Writer::Pc2Writer(const std::filesystem::path& path, int points, float start_frame, float sample_rate)
    : path_(path), points_(points) {
    if (points < 0) throw Error("Pc2Writer " + path.string() + ": negative point count " + std::to_string(points));
    out_.open(path, std::ios::binary | std::ios::trunc);
    if (!out_) throw IoError(path, "cannot open for writing");
    std::array<char, kHeaderBytes> h{};
    char* p = h.data();
    std::memcpy(p, kMagic, sizeof kMagic);
    p += sizeof kMagic;
    put<std::int32_t>(p, 1);
    put<std::int32_t>(p, points);
    put<float>(p, start_frame);
    put<float>(p, sample_rate);
    put<std::int32_t>(p, 0);
    out_.write(h.data(), h.size());
    out_.flush();
    if (!out_) throw IoError(path, "cannot write the header");
}

Pc2Writer::~Pc2Writer() {
    try {
        close();
    } catch (...) {
        // A destructor must not throw; the file already holds every completed frame.
    }
}

void Pc2Writer::write(const Eigen::MatrixX3d& V) {
    if (!out_.is_open()) throw Error("Pc2Writer " + path_.string() + ": write after close");
    if (V.rows() != points_)
        throw Error("Pc2Writer " + path_.string() + ": frame has " + std::to_string(V.rows()) + " points, cache has " +
                    std::to_string(points_));
    std::vector<float>& buf = buffer_;
    buf.resize(static_cast<size_t>(points_) * 3);
    for (int i = 0; i < points_; ++i)
        for (int d = 0; d < 3; ++d) buf[static_cast<size_t>(3 * i + d)] = static_cast<float>(V(i, d));
    out_.seekp(0, std::ios::end);
    out_.write(reinterpret_cast<const char*>(buf.data()), static_cast<std::streamsize>(buf.size() * sizeof(float)));
    out_.flush();
    if (!out_) throw IoError(path_, "write failed at sample " + std::to_string(samples_));
    // Count the frame only once its data is on disk: a reader then never sees a frame that is
    // not all there.
    ++samples_;
    const std::int32_t n = samples_;
    out_.seekp(kSamplesOffset);
    out_.write(reinterpret_cast<const char*>(&n), sizeof n);
    out_.flush();
    if (!out_) throw IoError(path_, "cannot update the sample count");
}

void Pc2Writer::close() {
    if (!out_.is_open()) return;
    out_.close();
    if (out_.fail()) throw IoError(path_, "close failed");
}

std::vector<Eigen::MatrixX3d> read_pc2(const std::filesystem::path& path, Pc2Header* header) {
    std::ifstream in(path, std::ios::binary);
    if (!in) throw IoError(path, "cannot open for reading");
    std::error_code ec;
    const auto size = std::filesystem::file_size(path, ec);
    if (ec) throw IoError(path, "cannot get the size: " + ec.message());
    if (size < static_cast<std::uintmax_t>(kHeaderBytes))
        throw FormatError(path, 0, "file is " + std::to_string(size) + " bytes, a PC2 header needs 32");
    std::array<char, kHeaderBytes> h{};
    in.read(h.data(), h.size());
    if (!in) throw FormatError(path, 0, "cannot read the header");
    if (std::memcmp(h.data(), kMagic, sizeof kMagic) != 0)
        throw FormatError(path, 0, "not a PC2 file (no POINTCACHE2 signature)");
    Pc2Header hd;
    const auto version = get<std::int32_t>(h.data() + 12);
    hd.points = get<std::int32_t>(h.data() + 16);
    hd.start_frame = get<float>(h.data() + 20);
    hd.sample_rate = get<float>(h.data() + 24);
    hd.samples = get<std::int32_t>(h.data() + 28);
    if (version != 1) throw FormatError(path, 12, "version " + std::to_string(version) + ", expected 1");
    if (hd.points < 0) throw FormatError(path, 16, "negative point count " + std::to_string(hd.points));
    if (hd.samples < 0) throw FormatError(path, 28, "negative sample count " + std::to_string(hd.samples));
    const std::uint64_t frame_bytes = static_cast<std::uint64_t>(hd.points) * 12;
    const std::uint64_t need = frame_bytes * static_cast<std::uint64_t>(hd.samples);  // < 2^31 * 12 * 2^31: no overflow
    const std::uint64_t have = size - static_cast<std::uint64_t>(kHeaderBytes);
    if (need > have)
        throw FormatError(path, kHeaderBytes,
                          "header says " + std::to_string(hd.samples) + " samples of " + std::to_string(hd.points) +
                              " points (" + std::to_string(need) + " bytes) but only " + std::to_string(have) +
                              " bytes follow the header");
    if (header) *header = hd;
    std::vector<Eigen::MatrixX3d> frames;
    frames.reserve(static_cast<size_t>(hd.samples));
    std::vector<float> buf(static_cast<size_t>(hd.points) * 3);
    for (std::int32_t s = 0; s < hd.samples; ++s) {
        in.read(reinterpret_cast<char*>(buf.data()), static_cast<std::streamsize>(frame_bytes));
        if (!in)
            throw FormatError(path, kHeaderBytes + static_cast<std::int64_t>(frame_bytes) * s,
                              "cannot read sample " + std::to_string(s));
        Eigen::MatrixX3d V(hd.points, 3);
        for (int i = 0; i < hd.points; ++i)
            for (int d = 0; d < 3; ++d) V(i, d) = buf[static_cast<size_t>(3 * i + d)];
        frames.push_back(std::move(V));
    }
    return frames;
}

}  // namespace mofrag::replay
