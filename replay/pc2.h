#pragma once
#include <Eigen/Core>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <vector>

namespace mofrag::replay {

/// Header of a PC2 point cache (Blender Mesh Cache / 3ds Max Point Cache).
struct Pc2Header {
    std::int32_t points = 0;
    float start_frame = 0;
    float sample_rate = 1;  ///< frame step between samples (1 = every frame)
    std::int32_t samples = 0;
};

/// Streaming PC2 writer: frames are appended one at a time and the sample count in the
/// header is kept up to date, so a killed process leaves a readable file.
class Pc2Writer {
public:
    Pc2Writer(const std::filesystem::path& path, int points, float start_frame = 0,
              float sample_rate = 1);
    ~Pc2Writer();
    /// Appends one frame: #points × 3 positions (stored as float32). Throws on a wrong row
    /// count or an I/O failure.
    void write(const Eigen::MatrixX3d& V);
    /// Closes the file (also done by the destructor); later write() calls throw.
    void close();
    int samples() const { return samples_; }

private:
    std::filesystem::path path_;
    std::ofstream out_;
    int points_;
    int samples_ = 0;
    std::vector<float> buffer_;  // one frame, reused
};

/// All frames of a PC2: returns #samples matrices of #points × 3. Bytes after the last
/// counted sample (a frame being written when a writer was killed) are ignored; a file shorter
/// than its header's counts throws FormatError before anything is allocated.
std::vector<Eigen::MatrixX3d> read_pc2(const std::filesystem::path& path, Pc2Header* header = nullptr);

}  // namespace mofrag::replay
