// The launcher's credential check (see credentials.h).
#include "security/credentials.h"

#include <sys/stat.h>

#include <ctime>
#include <fstream>
#include <memory>
#include <sstream>

#include <openssl/bio.h>
#include <openssl/err.h>
#include <openssl/pem.h>
#include <openssl/pkcs7.h>
#include <openssl/x509.h>

namespace nrmc::security {
namespace {

struct Free {
  void operator()(BIO* p) const { BIO_free(p); }
  void operator()(X509* p) const { X509_free(p); }
  void operator()(EVP_PKEY* p) const { EVP_PKEY_free(p); }
  void operator()(PKCS7* p) const { PKCS7_free(p); }
  void operator()(STACK_OF(X509) * p) const { sk_X509_free(p); }
};
template <typename T>
using Ptr = std::unique_ptr<T, Free>;

Status Bad(const std::string& path, const std::string& what) {
  return Status::FailedPrecondition("security: " + path + ": " + what);
}

// OpenSSL's last error, for the message.
std::string SslError() {
  const unsigned long e = ERR_get_error();
  ERR_clear_error();
  if (e == 0) return "";
  char buf[256];
  ERR_error_string_n(e, buf, sizeof buf);
  return std::string(" (") + buf + ")";
}

Result<std::string> ReadFile(const std::string& path) {
  struct stat st {};
  if (stat(path.c_str(), &st) != 0) return Bad(path, "missing");
  if (!S_ISREG(st.st_mode)) return Bad(path, "not a regular file");
  if (st.st_size > (1 << 20)) return Bad(path, "over 1 MiB");
  std::ifstream in(path, std::ios::binary);
  std::ostringstream ss;
  ss << in.rdbuf();
  if (!in && !in.eof()) return Bad(path, "cannot be read");
  return ss.str();
}

Ptr<BIO> Memory(const std::string& text) { return Ptr<BIO>(BIO_new_mem_buf(text.data(), static_cast<int>(text.size()))); }

Result<Ptr<X509>> ReadCertificate(const std::string& path) {
  NRMC_ASSIGN_OR_RETURN(const std::string text, ReadFile(path));
  Ptr<BIO> bio = Memory(text);
  Ptr<X509> cert(PEM_read_bio_X509(bio.get(), nullptr, nullptr, nullptr));
  if (!cert) return Bad(path, "not a PEM certificate" + SslError());
  return cert;
}

// "now" is within the certificate's validity.
Status CheckCertificateTimes(X509* cert, const std::string& path) {
  if (X509_cmp_current_time(X509_get0_notBefore(cert)) >= 0) return Bad(path, "not valid yet");
  if (X509_cmp_current_time(X509_get0_notAfter(cert)) <= 0) return Bad(path, "expired");
  return Status::Ok();
}

// The certificate's subject as Cyclone compares it ("/C=EU/O=nrmc/CN=x").
std::string Subject(X509* cert) {
  char buf[512];
  X509_NAME_oneline(X509_get_subject_name(cert), buf, sizeof buf);
  return buf;
}

// The content of an S/MIME document signed by `ca` (signature checked,
// signer is the CA itself).
Result<std::string> SignedContent(const std::string& path, X509* ca, const std::string& ca_path) {
  NRMC_ASSIGN_OR_RETURN(const std::string text, ReadFile(path));
  Ptr<BIO> bio = Memory(text);
  BIO* detached = nullptr;
  Ptr<PKCS7> p7(SMIME_read_PKCS7(bio.get(), &detached));
  Ptr<BIO> content(detached);
  if (!p7) return Bad(path, "not an S/MIME signed document" + SslError());
  if (!PKCS7_type_is_signed(p7.get())) return Bad(path, "S/MIME but not signed");
  Ptr<STACK_OF(X509)> signers(PKCS7_get0_signers(p7.get(), nullptr, 0));
  if (!signers || sk_X509_num(signers.get()) != 1 || X509_cmp(sk_X509_value(signers.get(), 0), ca) != 0) {
    ERR_clear_error();
    return Bad(path, "not signed by the permissions CA " + ca_path);
  }
  Ptr<BIO> out(BIO_new(BIO_s_mem()));
  // The signer is the CA itself (compared above): check the signature, not a chain.
  if (PKCS7_verify(p7.get(), nullptr, nullptr, content.get(), out.get(), PKCS7_NOVERIFY | PKCS7_TEXT) != 1)
    return Bad(path, "signature does not verify with the permissions CA " + ca_path + SslError());
  char* data = nullptr;
  const long n = BIO_get_mem_data(out.get(), &data);
  return std::string(data, static_cast<size_t>(n));
}

// The text of <tag>...</tag> in xml, or empty.
std::string Element(const std::string& xml, const std::string& tag) {
  const size_t b = xml.find("<" + tag + ">");
  if (b == std::string::npos) return "";
  const size_t from = b + tag.size() + 2;
  const size_t e = xml.find("</" + tag + ">", from);
  if (e == std::string::npos) return "";
  std::string v = xml.substr(from, e - from);
  while (!v.empty() && std::isspace(static_cast<unsigned char>(v.back()))) v.pop_back();
  while (!v.empty() && std::isspace(static_cast<unsigned char>(v.front()))) v.erase(v.begin());
  return v;
}

// "YYYY-MM-DDThh:mm:ss" (UTC) as time_t; -1 when it is not that form.
std::time_t ParseIso(const std::string& s) {
  std::tm tm{};
  const char* end = strptime(s.c_str(), "%Y-%m-%dT%H:%M:%S", &tm);
  if (end == nullptr || (*end != '\0' && *end != 'Z' && *end != '+' && *end != '-' && *end != '.')) return -1;
  return timegm(&tm);
}

Status CheckPermissions(const std::string& xml, const std::string& path, const std::string& subject) {
  const std::string name = Element(xml, "subject_name");
  if (name.empty()) return Bad(path, "no <subject_name>");
  if (name != subject) return Bad(path, "subject_name " + name + " is not the certificate's subject " + subject);
  const std::time_t before = ParseIso(Element(xml, "not_before"));
  const std::time_t after = ParseIso(Element(xml, "not_after"));
  if (before < 0 || after < 0) return Bad(path, "<validity> needs not_before and not_after as YYYY-MM-DDThh:mm:ss");
  const std::time_t now = std::time(nullptr);
  if (now < before) return Bad(path, "permissions not valid before " + Element(xml, "not_before"));
  if (now > after) return Bad(path, "permissions expired at " + Element(xml, "not_after"));
  return Status::Ok();
}

}  // namespace

Status CheckCredentials(const CredentialFiles& f) {
  NRMC_ASSIGN_OR_RETURN(Ptr<X509> identity_ca, ReadCertificate(f.identity_ca));
  NRMC_ASSIGN_OR_RETURN(Ptr<X509> permissions_ca, ReadCertificate(f.permissions_ca));
  NRMC_RETURN_IF_ERROR(CheckCertificateTimes(identity_ca.get(), f.identity_ca));
  NRMC_RETURN_IF_ERROR(CheckCertificateTimes(permissions_ca.get(), f.permissions_ca));
  NRMC_ASSIGN_OR_RETURN(Ptr<X509> cert, ReadCertificate(f.certificate));
  {
    Ptr<EVP_PKEY> ca_key(X509_get_pubkey(identity_ca.get()));
    if (!ca_key || X509_verify(cert.get(), ca_key.get()) != 1) {
      ERR_clear_error();
      return Bad(f.certificate, "not signed by the identity CA " + f.identity_ca);
    }
  }
  NRMC_RETURN_IF_ERROR(CheckCertificateTimes(cert.get(), f.certificate));
  {
    NRMC_ASSIGN_OR_RETURN(const std::string text, ReadFile(f.private_key));
    Ptr<BIO> bio = Memory(text);
    Ptr<EVP_PKEY> key(PEM_read_bio_PrivateKey(bio.get(), nullptr, nullptr, nullptr));
    if (!key) return Bad(f.private_key, "not a PEM private key (or encrypted)" + SslError());
    if (X509_check_private_key(cert.get(), key.get()) != 1) {
      ERR_clear_error();
      return Bad(f.private_key, "does not match the certificate " + f.certificate);
    }
  }
  NRMC_ASSIGN_OR_RETURN(const std::string governance,
                        SignedContent(f.governance, permissions_ca.get(), f.permissions_ca));
  if (governance.find("<domain_access_rules>") == std::string::npos)
    return Bad(f.governance, "signed, but not a governance document (no <domain_access_rules>)");
  NRMC_ASSIGN_OR_RETURN(const std::string permissions,
                        SignedContent(f.permissions, permissions_ca.get(), f.permissions_ca));
  return CheckPermissions(permissions, f.permissions, Subject(cert.get()));
}

}  // namespace nrmc::security
