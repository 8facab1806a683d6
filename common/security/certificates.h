// A private certificate authority and the certificates a GRACE stack needs,
// made with OpenSSL's library (ECDSA P-256, SHA-256 signatures): what
// `grace certs` and `grace up --tls` write. For production, certificates come
// from the operator's own CA (cert-manager in Kubernetes); this is for local
// stacks, tests and first deployments.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "common/core/status.h"

namespace grace::security {

struct PemPair {
  std::string certificate{};
  std::string private_key{};
};

struct CertificateRequest {
  std::string common_name{};
  std::vector<std::string> dns_names{};     // subjectAltName DNS entries
  std::vector<std::string> ip_addresses{};  // subjectAltName IP entries ("127.0.0.1", "::1")
  bool server = false;                    // extendedKeyUsage serverAuth
  bool client = false;                    // extendedKeyUsage clientAuth
  int days = 365;
};

class CertificateAuthority {
 public:
  static StatusOr<CertificateAuthority> Create(const std::string& common_name, int days);
  static StatusOr<CertificateAuthority> FromPem(const PemPair& pem);
  CertificateAuthority(CertificateAuthority&&) noexcept;
  CertificateAuthority& operator=(CertificateAuthority&&) noexcept;
  ~CertificateAuthority();

  // A certificate signed by this CA for a fresh key.
  StatusOr<PemPair> Issue(const CertificateRequest& request) const;
  const PemPair& pem() const { return pem_; }

 private:
  struct Keys;
  CertificateAuthority(std::unique_ptr<Keys> keys, PemPair pem);
  std::unique_ptr<Keys> keys_;
  PemPair pem_;
};

// Checks that cert_pem holds at least one certificate, key_pem a private key,
// and that the key belongs to the first certificate. what names the flags
// in the message ("--tls-cert / --tls-key").
Status CheckKeyPair(const std::string& cert_pem, const std::string& key_pem, const std::string& what);
// Checks that pem holds at least one certificate.
Status CheckCertificates(const std::string& pem, const std::string& what);

// The DNS and URI subject alternative names of the first certificate in pem
// (tests and diagnostics).
StatusOr<std::vector<std::string>> SubjectAltNames(const std::string& pem);

}  // namespace grace::security
