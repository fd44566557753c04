// The weighted rigid alignment against closed-form ground truth: a known rotation and
// translation applied to random points, exact when noise-free, and the defining properties
// of the weighted least-squares optimum when not.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <atomic>
#include <cmath>
#include <cstdlib>
#include <limits>
#include <new>
#include <random>

#include "core/rigid_alignment.h"

// ---- allocation counting ----------------------------------------------------------------
// Every malloc-family call from code linked statically into this executable (the core
// library, Eigen inside it, this file) goes through these wrappers (see CMakeLists.txt), and
// operator new is replaced to go through malloc, so the counter sees every heap allocation.
namespace {
std::atomic<long> g_allocations{0};
}

extern "C" {
void* __real_malloc(std::size_t n);
void* __real_calloc(std::size_t k, std::size_t n);
void* __real_realloc(void* p, std::size_t n);
void* __real_aligned_alloc(std::size_t a, std::size_t n);
int __real_posix_memalign(void** p, std::size_t a, std::size_t n);
void* __wrap_malloc(std::size_t n) {
    ++g_allocations;
    return __real_malloc(n);
}
void* __wrap_calloc(std::size_t k, std::size_t n) {
    ++g_allocations;
    return __real_calloc(k, n);
}
void* __wrap_realloc(void* p, std::size_t n) {
    ++g_allocations;
    return __real_realloc(p, n);
}
void* __wrap_aligned_alloc(std::size_t a, std::size_t n) {
    ++g_allocations;
    return __real_aligned_alloc(a, n);
}
int __wrap_posix_memalign(void** p, std::size_t a, std::size_t n) {
    ++g_allocations;
    return __real_posix_memalign(p, a, n);
}
}

// GCC sees free() on memory from operator new once these are inlined; here they are one pair.
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wmismatched-new-delete"
void* operator new(std::size_t n) {
    if (void* p = std::malloc(n ? n : 1)) return p;
    throw std::bad_alloc();
}
void* operator new[](std::size_t n) { return operator new(n); }
void* operator new(std::size_t n, const std::nothrow_t&) noexcept { return std::malloc(n ? n : 1); }
void* operator new[](std::size_t n, const std::nothrow_t&) noexcept { return std::malloc(n ? n : 1); }
void operator delete(void* p) noexcept { std::free(p); }
void operator delete[](void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t) noexcept { std::free(p); }
void operator delete(void* p, const std::nothrow_t&) noexcept { std::free(p); }
void operator delete[](void* p, const std::nothrow_t&) noexcept { std::free(p); }
#pragma GCC diagnostic pop

namespace mofrag {
namespace {

using RowPoints = Eigen::Matrix<double, Eigen::Dynamic, 3, Eigen::RowMajor>;

Eigen::Isometry3d known_motion() {
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    T.linear() = Eigen::AngleAxisd(2.1, Eigen::Vector3d(-1, 3, 2).normalized()).toRotationMatrix();
    T.translation() = Eigen::Vector3d(1200, -800, 1500);
    return T;
}

// n points around a world-space centre ~1 m from the origin, spread ~50 mm (a face).
Eigen::MatrixX3d random_points(int n, unsigned seed) {
    std::mt19937 rng(seed);
    std::normal_distribution<double> g(0, 50);
    Eigen::MatrixX3d P(n, 3);
    for (int i = 0; i < n; ++i) P.row(i) = Eigen::RowVector3d(g(rng), g(rng), g(rng)) + Eigen::RowVector3d(600, 900, 300);
    return P;
}

Eigen::MatrixX3d moved(const Eigen::Isometry3d& T, const Eigen::MatrixX3d& P) {
    return ((P * T.linear().transpose()).rowwise() + T.translation().transpose()).eval();
}

double rotation_error(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b) {
    return (a.linear() - b.linear()).cwiseAbs().maxCoeff();
}
double translation_error(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b) {
    return (a.translation() - b.translation()).norm();
}

double weighted_cost(const Eigen::Isometry3d& T, const Eigen::MatrixX3d& from, const Eigen::MatrixX3d& to,
                     const Eigen::VectorXd& w) {
    double c = 0;
    for (Eigen::Index i = 0; i < from.rows(); ++i)
        c += w[i] * (T * Eigen::Vector3d(from.row(i).transpose()) - to.row(i).transpose()).squaredNorm();
    return c;
}

TEST(RigidAlignment, NoiseFreeRecoversTheKnownMotion) {
    const Eigen::MatrixX3d a = random_points(12, 1);
    const Eigen::Isometry3d T = known_motion();
    const Eigen::MatrixX3d b = moved(T, a);
    const auto F = rigid_alignment(a, b);
    ASSERT_TRUE(F.has_value());
    EXPECT_LT(rotation_error(*F, T), 1e-12);
    EXPECT_LT(translation_error(*F, T), 1e-9);  // mm, at ~2 m from the origin
    EXPECT_NEAR(F->linear().determinant(), 1.0, 1e-12);
    // The column form gives the same transform.
    const Eigen::Matrix3Xd ac = a.transpose(), bc = b.transpose();
    const auto G = rigid_alignment(ac, bc, nullptr);
    ASSERT_TRUE(G.has_value());
    EXPECT_LT((G->matrix() - F->matrix()).cwiseAbs().maxCoeff(), 1e-12);
    // Exactly three points suffice.
    const auto H = rigid_alignment(Eigen::MatrixX3d(a.topRows(3)), Eigen::MatrixX3d(b.topRows(3)));
    ASSERT_TRUE(H.has_value());
    EXPECT_LT(rotation_error(*H, T), 1e-9);
    EXPECT_LT(translation_error(*H, T), 1e-6);
}

TEST(RigidAlignment, PlanarPointsGiveAProperRotation) {
    // Points in a plane: the cross-covariance has rank 2 and an SVD may return a reflection.
    Eigen::MatrixX3d a = random_points(8, 2);
    a.col(2).setConstant(300);
    const Eigen::Isometry3d T = known_motion();
    const auto F = rigid_alignment(a, moved(T, a));
    ASSERT_TRUE(F.has_value());
    EXPECT_NEAR(F->linear().determinant(), 1.0, 1e-12);
    EXPECT_LT(rotation_error(*F, T), 1e-9);
    EXPECT_LT(translation_error(*F, T), 1e-6);
}

TEST(RigidAlignment, MirrorImageGivesARotationNotTheReflection) {
    const Eigen::MatrixX3d a = random_points(10, 3);
    Eigen::MatrixX3d b = a;
    b.col(0) = -b.col(0);  // a reflection: no rotation reproduces it
    const auto F = rigid_alignment(a, b);
    ASSERT_TRUE(F.has_value());
    EXPECT_NEAR(F->linear().determinant(), 1.0, 1e-12);
    EXPECT_LT((F->linear().transpose() * F->linear() - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff(), 1e-12);
}

TEST(RigidAlignment, IntegerWeightsEqualRepeatedPoints) {
    // Σ wᵢ |T aᵢ − bᵢ|² with wᵢ = k is the unweighted sum with point i listed k times.
    const Eigen::MatrixX3d a = random_points(6, 4);
    Eigen::MatrixX3d b = moved(known_motion(), a);
    std::mt19937 rng(9);
    std::normal_distribution<double> noise(0, 2);
    for (Eigen::Index i = 0; i < b.rows(); ++i) b.row(i) += Eigen::RowVector3d(noise(rng), noise(rng), noise(rng));
    const Eigen::VectorXd w = (Eigen::VectorXd(6) << 1, 3, 2, 1, 4, 2).finished();
    Eigen::MatrixX3d ar(static_cast<Eigen::Index>(w.sum()), 3), br(ar.rows(), 3);
    for (Eigen::Index i = 0, k = 0; i < a.rows(); ++i)
        for (int c = 0; c < static_cast<int>(w[i]); ++c, ++k) {
            ar.row(k) = a.row(i);
            br.row(k) = b.row(i);
        }
    const auto F = rigid_alignment(a, b, w);
    const auto R = rigid_alignment(ar, br);
    ASSERT_TRUE(F && R);
    EXPECT_LT(rotation_error(*F, *R), 1e-12);
    EXPECT_LT(translation_error(*F, *R), 1e-9);
    // ...and differs from the unweighted fit (the weights matter).
    const auto U = rigid_alignment(a, b);
    ASSERT_TRUE(U);
    EXPECT_GT(translation_error(*F, *U), 1e-3);
}

TEST(RigidAlignment, NoisyWeightedFitIsTheWeightedLeastSquaresMinimum) {
    const Eigen::MatrixX3d a = random_points(15, 5);
    Eigen::MatrixX3d b = moved(known_motion(), a);
    std::mt19937 rng(11);
    std::normal_distribution<double> noise(0, 1);
    std::uniform_real_distribution<double> uw(0.1, 3);
    Eigen::VectorXd w(15);
    for (Eigen::Index i = 0; i < 15; ++i) {
        b.row(i) += Eigen::RowVector3d(noise(rng), noise(rng), noise(rng));
        w[i] = uw(rng);
    }
    const auto F = rigid_alignment(a, b, w);
    ASSERT_TRUE(F);
    // First-order conditions of the optimum: the weighted residuals sum to zero (translation)
    // and have no net moment about the weighted centroid of the targets (rotation).
    Eigen::Vector3d sum_r = Eigen::Vector3d::Zero(), moment = Eigen::Vector3d::Zero(), cb = Eigen::Vector3d::Zero();
    for (Eigen::Index i = 0; i < 15; ++i) cb += w[i] * b.row(i).transpose();
    cb /= w.sum();
    for (Eigen::Index i = 0; i < 15; ++i) {
        const Eigen::Vector3d p = *F * Eigen::Vector3d(a.row(i).transpose());
        const Eigen::Vector3d r = p - b.row(i).transpose();
        sum_r += w[i] * r;
        moment += w[i] * (p - cb).cross(r);
    }
    EXPECT_LT(sum_r.norm(), 1e-9);
    EXPECT_LT(moment.norm(), 1e-7);
    // Second order: every small rigid perturbation costs more.
    const double best = weighted_cost(*F, a, b, w);
    for (int axis = 0; axis < 3; ++axis)
        for (double d : {-1e-3, 1e-3}) {
            Eigen::Isometry3d P = *F;
            P.translation()[axis] += d * 100;
            EXPECT_GT(weighted_cost(P, a, b, w), best);
            Eigen::Isometry3d Q = Eigen::Isometry3d::Identity();
            Q.linear() = Eigen::AngleAxisd(d, Eigen::Vector3d::Unit(axis)).toRotationMatrix();
            Q = Eigen::Translation3d(cb) * Q * Eigen::Translation3d(-cb) * *F;
            EXPECT_GT(weighted_cost(Q, a, b, w), best);
        }
}

TEST(RigidAlignment, ZeroWeightOutliersAndNonFinitePointsAreLeftOut) {
    const Eigen::MatrixX3d a = random_points(9, 6);
    const Eigen::Isometry3d T = known_motion();
    Eigen::MatrixX3d b = moved(T, a);
    b.row(2) += Eigen::RowVector3d(150, -40, 90);  // gross outliers
    b.row(7) += Eigen::RowVector3d(-80, 0, 300);
    Eigen::VectorXd w = Eigen::VectorXd::Ones(9);
    w[2] = 0;
    w[7] = 0;
    const auto F = rigid_alignment(a, b, w);
    ASSERT_TRUE(F);
    EXPECT_LT(rotation_error(*F, T), 1e-12);
    EXPECT_LT(translation_error(*F, T), 1e-9);
    // With the outliers at full weight the fit is pulled away.
    const auto U = rigid_alignment(a, b);
    ASSERT_TRUE(U);
    EXPECT_GT(translation_error(*U, T), 1.0);
    // A NaN or infinite coordinate, or a NaN weight, removes that point only.
    Eigen::MatrixX3d c = moved(T, a);
    c(4, 1) = std::numeric_limits<double>::quiet_NaN();
    Eigen::MatrixX3d a2 = a;
    a2(5, 0) = std::numeric_limits<double>::infinity();
    Eigen::VectorXd w2 = Eigen::VectorXd::Ones(9);
    w2[6] = std::numeric_limits<double>::quiet_NaN();
    w2[1] = -1;
    const auto G = rigid_alignment(a2, c, w2);
    ASSERT_TRUE(G);
    EXPECT_LT(rotation_error(*G, T), 1e-12);
    EXPECT_LT(translation_error(*G, T), 1e-9);
}

TEST(RigidAlignment, FewerThanThreeUsablePointsGiveNothing) {
    const Eigen::MatrixX3d a = random_points(3, 7);
    const Eigen::MatrixX3d b = moved(known_motion(), a);
    EXPECT_FALSE(rigid_alignment(Eigen::MatrixX3d(a.topRows(2)), Eigen::MatrixX3d(b.topRows(2))));
    EXPECT_FALSE(rigid_alignment(Eigen::MatrixX3d(0, 3), Eigen::MatrixX3d(0, 3)));
    EXPECT_FALSE(rigid_alignment(a, b, Eigen::Vector3d(1, 0, 1)));
    Eigen::MatrixX3d c = b;
    c(1, 2) = std::numeric_limits<double>::quiet_NaN();
    EXPECT_FALSE(rigid_alignment(a, c));
    const double w[3] = {1, 1, 0};
    const Eigen::Matrix3Xd ac = a.transpose(), bc = b.transpose();
    EXPECT_FALSE(rigid_alignment(ac, bc, w));
    EXPECT_TRUE(rigid_alignment(ac, bc, nullptr));
    // Mismatched sizes are not a fit either.
    EXPECT_FALSE(rigid_alignment(a, Eigen::MatrixX3d(b.topRows(2))));
    EXPECT_FALSE(rigid_alignment(a, b, Eigen::VectorXd::Ones(4)));
}

TEST(RigidAlignment, CollinearOrRepeatedPointsGiveNothing) {
    const Eigen::Isometry3d T = known_motion();
    Eigen::MatrixX3d line(5, 3);
    for (int i = 0; i < 5; ++i) line.row(i) = Eigen::RowVector3d(1000, -200, 400) + 17.0 * i * Eigen::RowVector3d(1, -2, 0.5);
    EXPECT_FALSE(rigid_alignment(line, moved(T, line)));
    const Eigen::MatrixX3d same = Eigen::MatrixX3d::Constant(4, 3, 250.0);
    EXPECT_FALSE(rigid_alignment(same, moved(T, same)));
    // Two distinct positions, each repeated: still a line.
    Eigen::MatrixX3d two(4, 3);
    two << 0, 0, 0, 0, 0, 0, 10, 20, 30, 10, 20, 30;
    EXPECT_FALSE(rigid_alignment(two, moved(T, two)));
    // A point off the line, weighted out, does not rescue it; weighted in, it does.
    Eigen::MatrixX3d more(6, 3);
    more.topRows(5) = line;
    more.row(5) = Eigen::RowVector3d(1000, 0, 0);
    Eigen::VectorXd w = Eigen::VectorXd::Ones(6);
    w[5] = 0;
    EXPECT_FALSE(rigid_alignment(more, moved(T, more), w));
    w[5] = 1;
    const auto F = rigid_alignment(more, moved(T, more), w);
    ASSERT_TRUE(F);
    EXPECT_LT(rotation_error(*F, T), 1e-9);
}

TEST(RigidAlignment, ColumnFormNeverAllocates) {
    const Eigen::MatrixX3d a = random_points(40, 8);
    const Eigen::Isometry3d T = known_motion();
    const Eigen::Matrix3Xd ac = a.transpose(), bc = moved(T, a).transpose();
    const RowPoints ar = a, br = moved(T, a);  // #points × 3 row-major, as core Positions
    std::vector<double> w(40, 1.0);
    w[3] = 0;
    // The counter does see allocations, Eigen's included.
    long before = g_allocations.load();
    {
        Eigen::MatrixXd probe(30, 30);
        probe.setZero();
        auto* q = new int(3);
        EXPECT_EQ(*q + probe(0, 0), 3);
        delete q;
    }
    EXPECT_GE(g_allocations.load() - before, 2);

    std::optional<Eigen::Isometry3d> F, G, B, H;
    before = g_allocations.load();
    F = rigid_alignment(ac, bc, nullptr);
    G = rigid_alignment(ar.transpose(), br.transpose(), w.data());
    B = rigid_alignment(ar.topRows(40).transpose(), br.topRows(40).transpose(), w.data());
    H = rigid_alignment(ac.leftCols(2), bc.leftCols(2), nullptr);  // the failure path too
    const long during = g_allocations.load() - before;
    EXPECT_EQ(during, 0);
    ASSERT_TRUE(F && G && B);
    EXPECT_FALSE(H);
    EXPECT_LT(rotation_error(*F, T), 1e-12);
    EXPECT_LT(rotation_error(*G, T), 1e-12);
}

}  // namespace
}  // namespace mofrag
