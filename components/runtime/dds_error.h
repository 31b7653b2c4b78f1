// One wrapper turns a negative dds_* return code into a Status that names the
// failing call (dds_strretcode gives the reason).
#pragma once

#include <string>

#include <dds/dds.h>

#include "core/status.h"

namespace nrmc::runtime {

// OK for rc >= 0; otherwise "<call>: <reason> (rc)".
inline Status DdsCheck(dds_return_t rc, const char* call) {
  if (rc >= 0) return Status::Ok();
  return Status::Internal(std::string(call) + ": " + dds_strretcode(rc) + " (" + std::to_string(rc) + ")");
}

// Returns the error Status of a failed dds_* call from the enclosing function.
#define NRMC_DDS_CHECK(call_expr, name)                                              \
  do {                                                                               \
    const dds_return_t nrmc_rc_ = (call_expr);                                       \
    if (nrmc_rc_ < 0) return ::nrmc::runtime::DdsCheck(nrmc_rc_, name);              \
  } while (0)

}  // namespace nrmc::runtime
