// The exit codes of the five processes (NodeMain) and what they tell the
// launcher. Header only, no dependencies: nrmc-launch (which has no DDS)
// includes it to decide what a restart can help (docs/design.md, "Failing
// fast").
#pragma once

namespace nrmc::runtime {

// Done: the run ended, or SIGINT/SIGTERM stopped the node.
inline constexpr int kExitDone = 0;
// The node failed: its Run returned an error (e.g. "frame 123: feature 1 lost
// for 11 frames"), printed last on stderr as "<name>: failed: <cause>" and,
// where the node has a status writer, published as STATE_FAILED with the
// cause. A failure of the run, not a crash: the same configuration fails the
// same way again, so the launcher does not restart it.
inline constexpr int kExitFailed = 1;
// Bad flags or configuration: not restarted either.
inline constexpr int kExitUsage = 2;
// Anything else (a signal, an abort) is a crash, which a restart policy
// (compose ON_FAILURE) may restart.

}  // namespace nrmc::runtime
