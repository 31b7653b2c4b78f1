// The launcher's own check of a process's DDS Security credentials before
// anything starts (docs/design.md, "Security"): Cyclone reports every local
// problem as "Error occurred while validating local permission(s)", and a
// private key that does not match its certificate fails only at the
// handshake, so each file is checked here and the bad one named. OpenSSL
// (libcrypto), no DDS.
#pragma once

#include "core/status.h"
#include "security/policy.h"

namespace nrmc::security {

// Every file exists and parses; the certificate is signed by the identity
// CA and valid now; the private key matches the certificate; governance and
// permissions are S/MIME signed by the permissions CA; the permissions'
// subject_name is the certificate's subject and their validity holds now.
// Error (FailedPrecondition) names the file and what is wrong with it.
Status CheckCredentials(const CredentialFiles& files);

}  // namespace nrmc::security
