// The online call allocates nothing: predict() is counted against an interposed malloc.
#include <gtest/gtest.h>

#include <atomic>
#include <cstdlib>

#include "eigenskill/skill.hpp"
#include "helpers.hpp"

#if defined(__SANITIZE_ADDRESS__)
TEST(NoAlloc, SkippedUnderAddressSanitizer) { GTEST_SKIP() << "ASan owns malloc"; }
#else
namespace {
std::atomic<long> g_allocations{0};
std::atomic<bool> g_counting{false};
}  // namespace
extern "C" void* __libc_malloc(std::size_t);
extern "C" void* malloc(std::size_t n) {
  if (g_counting.load(std::memory_order_relaxed)) g_allocations.fetch_add(1, std::memory_order_relaxed);
  return __libc_malloc(n);
}

using namespace eigenskill;
using namespace testing_helpers;

TEST(NoAlloc, PredictAllocatesNothing) {
  const TempDir dir("noalloc");
  DatasetWriter w(dir.string(), {"image"}, {"dx", "dy", "fz"}, {"dx", "dy"});
  for (int i = 0; i < 60; ++i) {
    const double x = (i % 8) / 3.5 - 1, y = (i / 8) / 3.5 - 1;
    w.add(Frame{{texture(40, 30, 3 * x, 3 * y, 0)}, {}}, {-x, -y, 1.0 + 0.1 * x});
  }
  w.finish();
  const Dataset d = Dataset::open(dir.string());
  for (auto kind : {ControllerKind::bspline, ControllerKind::knn, ControllerKind::linear}) {
    SkillOptions o;
    o.eigenspace.components = 4;
    o.controller = kind;
    o.inputs = {"fz"};
    const SkillModel m = SkillModel::fit(d, o);
    const Frame f = m.load_frame(d, 5);
    Prediction p = m.make_prediction();
    m.predict(f, p);  // warm up
    g_allocations = 0;
    g_counting = true;
    for (int i = 0; i < 10; ++i) m.predict(f, p);
    g_counting = false;
    EXPECT_EQ(g_allocations.load(), 0) << to_string(kind);
    EXPECT_EQ(p.status, PredictStatus::ok);
  }
}
#endif
