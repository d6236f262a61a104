// Internal: the online projection's pass over the eigenvectors in two halves, the second on a
// helper thread when set_online_threads(2) is in effect (eigenspace.hpp). The halves are fixed by
// the data alone and their partial sums are added by the caller in order, so the result does not
// depend on which thread ran which half, nor on the setting.
#pragma once

namespace eigenskill::detail {

// Runs fn(ctx, 0) on this thread and fn(ctx, 1) on the helper when it is awake and free. The
// caller never waits for a sleeping or busy helper: it runs half 1 itself unless the helper has
// already started it. Never allocates, never throws (fn must not throw).
void run_halves(void (*fn)(void*, int), void* ctx) noexcept;

template <typename F>
void halves(F& f) noexcept {
  run_halves([](void* c, int h) { (*static_cast<F*>(c))(h); }, &f);
}

}  // namespace eigenskill::detail
