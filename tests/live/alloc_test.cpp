// Zero heap allocations per frame in the engine: every operator new of this executable is
// counted while frames go through the cleaning chain, the face and the statistics sink.
#include <gtest/gtest.h>

#include <atomic>
#include <cstdlib>
#include <new>

// The replaced operators pair malloc with free themselves; GCC cannot see that.
#pragma GCC diagnostic ignored "-Wmismatched-new-delete"

#include "live/engine.h"
#include "live/faces.h"
#include "live/stats.h"
#include "tests/live/fixture.h"

namespace {
std::atomic<long> g_allocations{0};
}

void* operator new(std::size_t n) {
    g_allocations.fetch_add(1, std::memory_order_relaxed);
    if (void* p = std::malloc(n ? n : 1)) return p;
    throw std::bad_alloc();
}
void* operator new[](std::size_t n) { return ::operator new(n); }
void* operator new(std::size_t n, std::align_val_t a) {
    g_allocations.fetch_add(1, std::memory_order_relaxed);
    const std::size_t al = static_cast<std::size_t>(a);
    if (void* p = std::aligned_alloc(al, (n + al - 1) / al * al)) return p;
    throw std::bad_alloc();
}
void* operator new[](std::size_t n, std::align_val_t a) { return ::operator new(n, a); }
void operator delete(void* p) noexcept { std::free(p); }
void operator delete[](void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t) noexcept { std::free(p); }
void operator delete(void* p, std::align_val_t) noexcept { std::free(p); }
void operator delete[](void* p, std::align_val_t) noexcept { std::free(p); }
void operator delete(void* p, std::size_t, std::align_val_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t, std::align_val_t) noexcept { std::free(p); }

using namespace mofrag;

TEST(LiveAllocations, NonePerFrameWithFaceAndStatistics) {
    const sim::FaceRig rig = sim::procedural_rig();
    const test::RigTake rt = test::rig_take(rig, 300);
    auto face = std::make_shared<const deform::FaceBinding>(live::rig_binding(rig));
    SteadyClock clock;  // real stage timing, as live
    live::Engine engine(rt.take.layout, rt.take.rate_hz, {}, face, &clock);
    live::StatsSink stats;
    engine.add_sink(&stats);
    stats.begin(engine);
    // Warm-up: the first frames set up the filters, the reference and the stable markers.
    for (int k = 0; k < 150; ++k) engine.process(rt.take.frames[static_cast<size_t>(k)]);
    const long before = g_allocations.load();
    for (int k = 150; k < 300; ++k) engine.process(rt.take.frames[static_cast<size_t>(k)]);
    const long during = g_allocations.load() - before;
    EXPECT_EQ(during, 0) << during << " allocations in 150 frames";
    EXPECT_EQ(stats.report().frames, 300);
    EXPECT_EQ(stats.report().face_frames, 300);
    // The counter does count: a copy of a frame allocates.
    const long c0 = g_allocations.load();
    MarkerFrame copy = rt.take.frames[0];
    EXPECT_GT(g_allocations.load(), c0);
    (void)copy;
}

// The same with rigid parts on the face: a head part and a jaw part (fitted to the chin and
// lower-lip markers every frame).
TEST(LiveAllocations, NonePerFrameWithRigidParts) {
    const sim::FaceRig rig = sim::procedural_rig();
    const test::RigTake rt = test::rig_take(rig, 300);
    deform::FaceBinding b = live::rig_binding(rig);
    std::vector<int> head, jaw;
    for (int v = 0; v < b.mesh->vertex_count() && jaw.size() < 200; v += 7) {
        head.push_back(v);
        if (v + 1 < b.mesh->vertex_count()) jaw.push_back(v + 1);
    }
    b.rigid_parts = {deform::RigidPart{"head part", head, deform::RigidPart::Follows::head},
                     deform::RigidPart{"jaw part", jaw, deform::RigidPart::Follows::jaw}};
    auto face = std::make_shared<const deform::FaceBinding>(std::move(b));
    SteadyClock clock;
    live::Engine engine(rt.take.layout, rt.take.rate_hz, {}, face, &clock);
    ASSERT_TRUE(engine.face());
    ASSERT_GE(engine.face()->jaw_markers().size(), 3u);
    for (int k = 0; k < 150; ++k) engine.process(rt.take.frames[static_cast<size_t>(k)]);
    const long before = g_allocations.load();
    for (int k = 150; k < 300; ++k) engine.process(rt.take.frames[static_cast<size_t>(k)]);
    const long during = g_allocations.load() - before;
    EXPECT_EQ(during, 0) << during << " allocations in 150 frames";
}
