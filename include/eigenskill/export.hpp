// eigenskill/export.hpp — what the shared libraries show: they are built with hidden visibility
// (-fvisibility=hidden), so only what a public header marks EIGENSKILL_EXPORT is exported; the
// internals (detail::, the private headers under src/) stay inside the library.
#pragma once

#if defined(__GNUC__) || defined(__clang__)
#define EIGENSKILL_EXPORT __attribute__((visibility("default")))
#else
#define EIGENSKILL_EXPORT
#endif
