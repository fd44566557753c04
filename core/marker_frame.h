#pragma once
#include <Eigen/Core>
#include <cstdint>
#include <optional>
#include <vector>

#include "core/timecode.h"

namespace mofrag {

/// What a sample of one marker in one frame is. Occlusion is data, never a NaN sentinel.
enum class SampleState : std::uint8_t {
    Occluded = 0,   ///< no measurement and no estimate: position is meaningless
    Measured = 1,   ///< as captured (possibly filtered)
    Predicted = 2,  ///< estimated online through a short gap (never a measurement)
    Filled = 3,     ///< filled offline (DCT, PCA, donor, interpolation)
    Rejected = 4,   ///< a measurement existed but was rejected as an outlier
};

/// True if the position of a sample in this state is usable (measured, predicted, filled).
constexpr bool has_position(SampleState s) {
    return s == SampleState::Measured || s == SampleState::Predicted || s == SampleState::Filled;
}

/// Row-major #markers × 3 positions; rows follow a MarkerLayout.
using Positions = Eigen::Matrix<double, Eigen::Dynamic, 3, Eigen::RowMajor>;

/// One frame of marker data. Row i of every per-marker array is marker i of the layout.
struct MarkerFrame {
    std::int64_t index = 0;        ///< source frame number (file frame or feed frame id)
    double source_time_s = 0;      ///< time stamp from the source (file: index / rate)
    double receive_time_s = 0;     ///< local receive time (feed); equals source time on replay
    std::optional<Timecode> timecode;
    Positions P;                   ///< #markers × 3, mm, capture space (or head space once stabilised)
    std::vector<SampleState> state;  ///< #markers
    Eigen::VectorXf residual;      ///< #markers, mm (C3D residual word); 0 where unknown

    MarkerFrame() = default;
    /// A frame of n markers, all occluded, positions zero.
    explicit MarkerFrame(int n);

    int size() const { return static_cast<int>(P.rows()); }
    bool valid(int i) const { return has_position(state[static_cast<size_t>(i)]); }
    int valid_count() const;
    /// Sets marker i as measured at p.
    void set(int i, const Eigen::Vector3d& p, SampleState s = SampleState::Measured);
};

}  // namespace mofrag
