#include "core/marker_frame.h"

namespace mofrag {

MarkerFrame::MarkerFrame(int n)
    : P(Positions::Zero(n, 3)),
      state(static_cast<size_t>(n), SampleState::Occluded),
      residual(Eigen::VectorXf::Zero(n)) {}

int MarkerFrame::valid_count() const {
    int c = 0;
    for (auto s : state) c += has_position(s) ? 1 : 0;
    return c;
}

void MarkerFrame::set(int i, const Eigen::Vector3d& p, SampleState s) {
    P.row(i) = p.transpose();
    state[static_cast<size_t>(i)] = s;
}

}  // namespace mofrag
