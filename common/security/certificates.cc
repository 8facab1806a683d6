#include "common/security/certificates.h"

#include <openssl/bio.h>
#include <openssl/err.h>
#include <openssl/evp.h>
#include <openssl/pem.h>
#include <openssl/rand.h>
#include <openssl/x509.h>
#include <openssl/x509v3.h>

#include <arpa/inet.h>

namespace grace::security {
namespace {

struct PkeyFree { void operator()(EVP_PKEY* k) const { EVP_PKEY_free(k); } };
struct X509Free { void operator()(X509* x) const { X509_free(x); } };
struct BioFree { void operator()(BIO* b) const { BIO_free(b); } };
using PkeyPtr = std::unique_ptr<EVP_PKEY, PkeyFree>;
using X509Ptr = std::unique_ptr<X509, X509Free>;
using BioPtr = std::unique_ptr<BIO, BioFree>;

std::string OpenSslError() {
  const unsigned long code = ERR_get_error();
  ERR_clear_error();
  if (code == 0) return "no OpenSSL error";
  char buffer[256];
  ERR_error_string_n(code, buffer, sizeof buffer);
  return buffer;
}

Status Fail(const std::string& what) { return Internal(what + ": " + OpenSslError()); }

StatusOr<PkeyPtr> NewKey() {
  PkeyPtr key(EVP_PKEY_Q_keygen(nullptr, nullptr, "EC", "P-256"));
  if (!key) return Fail("generating a P-256 key");
  return key;
}

StatusOr<std::string> BioText(BIO* bio) {
  char* data = nullptr;
  const long size = BIO_get_mem_data(bio, &data);
  if (size < 0 || data == nullptr) return Fail("reading a memory BIO");
  return std::string(data, static_cast<size_t>(size));
}

StatusOr<std::string> CertificatePem(X509* cert) {
  BioPtr bio(BIO_new(BIO_s_mem()));
  if (!bio || PEM_write_bio_X509(bio.get(), cert) != 1) return Fail("writing a certificate");
  return BioText(bio.get());
}

StatusOr<std::string> KeyPem(EVP_PKEY* key) {
  BioPtr bio(BIO_new(BIO_s_mem()));
  if (!bio || PEM_write_bio_PrivateKey(bio.get(), key, nullptr, nullptr, 0, nullptr, nullptr) != 1) {
    return Fail("writing a private key");
  }
  return BioText(bio.get());
}

Status AddExtension(X509* cert, X509* issuer, int nid, const std::string& value) {
  X509V3_CTX ctx;
  X509V3_set_ctx_nodb(&ctx);
  X509V3_set_ctx(&ctx, issuer, cert, nullptr, nullptr, 0);
  X509_EXTENSION* ext = X509V3_EXT_conf_nid(nullptr, &ctx, nid, value.c_str());
  if (ext == nullptr) return Fail("certificate extension " + std::string(OBJ_nid2sn(nid)) + "=" + value);
  const int added = X509_add_ext(cert, ext, -1);
  X509_EXTENSION_free(ext);
  return added == 1 ? Status::Ok() : Fail("adding extension " + std::string(OBJ_nid2sn(nid)));
}

// A certificate for `key` with subject CN=common_name, issued by issuer
// (self-signed when issuer is null), valid from an hour ago (clock skew).
StatusOr<X509Ptr> NewCertificate(const std::string& common_name, EVP_PKEY* key, X509* issuer, int days) {
  if (days < 1 || days > 3650) return InvalidArgument("certificate validity " + std::to_string(days) + " days is not in 1..3650");
  X509Ptr cert(X509_new());
  if (!cert || X509_set_version(cert.get(), 2) != 1) return Fail("creating a certificate");
  unsigned char serial[16];
  if (RAND_bytes(serial, sizeof serial) != 1) return Fail("drawing a serial number");
  serial[0] &= 0x7f;  // positive
  BIGNUM* bn = BN_bin2bn(serial, sizeof serial, nullptr);
  ASN1_INTEGER* asn = bn ? BN_to_ASN1_INTEGER(bn, X509_get_serialNumber(cert.get())) : nullptr;
  BN_free(bn);
  if (asn == nullptr) return Fail("setting a serial number");
  X509_gmtime_adj(X509_getm_notBefore(cert.get()), -3600);
  X509_gmtime_adj(X509_getm_notAfter(cert.get()), static_cast<long>(days) * 24 * 3600);
  X509_NAME* name = X509_get_subject_name(cert.get());
  X509_NAME_add_entry_by_txt(name, "O", MBSTRING_ASC, reinterpret_cast<const unsigned char*>("GRACE"), -1, -1, 0);
  if (X509_NAME_add_entry_by_txt(name, "CN", MBSTRING_UTF8,
                                 reinterpret_cast<const unsigned char*>(common_name.c_str()), -1, -1, 0) != 1) {
    return Fail("setting the subject name " + common_name);
  }
  X509_set_issuer_name(cert.get(), issuer ? X509_get_subject_name(issuer) : name);
  if (X509_set_pubkey(cert.get(), key) != 1) return Fail("setting the public key");
  return cert;
}

StatusOr<PkeyPtr> ReadKey(const std::string& pem) {
  BioPtr bio(BIO_new_mem_buf(pem.data(), static_cast<int>(pem.size())));
  PkeyPtr key(bio ? PEM_read_bio_PrivateKey(bio.get(), nullptr, nullptr, nullptr) : nullptr);
  if (!key) return InvalidArgument("no PEM private key found (" + OpenSslError() + ")");
  return key;
}

StatusOr<X509Ptr> ReadCertificate(const std::string& pem) {
  BioPtr bio(BIO_new_mem_buf(pem.data(), static_cast<int>(pem.size())));
  X509Ptr cert(bio ? PEM_read_bio_X509(bio.get(), nullptr, nullptr, nullptr) : nullptr);
  if (!cert) return InvalidArgument("no PEM certificate found (" + OpenSslError() + ")");
  return cert;
}

}  // namespace

struct CertificateAuthority::Keys {
  PkeyPtr key;
  X509Ptr cert;
};

CertificateAuthority::CertificateAuthority(std::unique_ptr<Keys> keys, PemPair pem)
    : keys_(std::move(keys)), pem_(std::move(pem)) {}
CertificateAuthority::CertificateAuthority(CertificateAuthority&&) noexcept = default;
CertificateAuthority& CertificateAuthority::operator=(CertificateAuthority&&) noexcept = default;
CertificateAuthority::~CertificateAuthority() = default;

StatusOr<CertificateAuthority> CertificateAuthority::Create(const std::string& common_name, int days) {
  auto keys = std::make_unique<Keys>();
  GRACE_ASSIGN_OR_RETURN(keys->key, NewKey());
  GRACE_ASSIGN_OR_RETURN(keys->cert, NewCertificate(common_name, keys->key.get(), nullptr, days));
  X509* cert = keys->cert.get();
  GRACE_RETURN_IF_ERROR(AddExtension(cert, cert, NID_basic_constraints, "critical,CA:TRUE,pathlen:0"));
  GRACE_RETURN_IF_ERROR(AddExtension(cert, cert, NID_key_usage, "critical,keyCertSign,cRLSign"));
  GRACE_RETURN_IF_ERROR(AddExtension(cert, cert, NID_subject_key_identifier, "hash"));
  if (X509_sign(cert, keys->key.get(), EVP_sha256()) == 0) return Fail("signing the CA certificate");
  PemPair pem;
  GRACE_ASSIGN_OR_RETURN(pem.certificate, CertificatePem(cert));
  GRACE_ASSIGN_OR_RETURN(pem.private_key, KeyPem(keys->key.get()));
  return CertificateAuthority(std::move(keys), std::move(pem));
}

StatusOr<CertificateAuthority> CertificateAuthority::FromPem(const PemPair& pem) {
  GRACE_RETURN_IF_ERROR(CheckKeyPair(pem.certificate, pem.private_key, "CA certificate / key"));
  auto keys = std::make_unique<Keys>();
  GRACE_ASSIGN_OR_RETURN(keys->key, ReadKey(pem.private_key));
  GRACE_ASSIGN_OR_RETURN(keys->cert, ReadCertificate(pem.certificate));
  if (X509_check_ca(keys->cert.get()) == 0) return InvalidArgument("the CA certificate is not a CA (basicConstraints)");
  return CertificateAuthority(std::move(keys), pem);
}

StatusOr<PemPair> CertificateAuthority::Issue(const CertificateRequest& request) const {
  if (request.common_name.empty()) return InvalidArgument("certificate request: common_name is empty");
  if (!request.server && !request.client) return InvalidArgument("certificate request: neither server nor client");
  GRACE_ASSIGN_OR_RETURN(PkeyPtr key, NewKey());
  GRACE_ASSIGN_OR_RETURN(X509Ptr cert, NewCertificate(request.common_name, key.get(), keys_->cert.get(), request.days));
  X509* c = cert.get();
  X509* issuer = keys_->cert.get();
  GRACE_RETURN_IF_ERROR(AddExtension(c, issuer, NID_basic_constraints, "critical,CA:FALSE"));
  GRACE_RETURN_IF_ERROR(AddExtension(c, issuer, NID_key_usage, "critical,digitalSignature,keyEncipherment"));
  std::string usage;
  if (request.server) usage = "serverAuth";
  if (request.client) usage += usage.empty() ? "clientAuth" : ",clientAuth";
  GRACE_RETURN_IF_ERROR(AddExtension(c, issuer, NID_ext_key_usage, usage));
  std::string san;
  for (const std::string& dns : request.dns_names) san += (san.empty() ? "DNS:" : ",DNS:") + dns;
  for (const std::string& ip : request.ip_addresses) {
    unsigned char buffer[16];
    if (inet_pton(AF_INET, ip.c_str(), buffer) != 1 && inet_pton(AF_INET6, ip.c_str(), buffer) != 1) {
      return InvalidArgument("certificate request: '" + ip + "' is not an IP address");
    }
    san += (san.empty() ? "IP:" : ",IP:") + ip;
  }
  if (!san.empty()) GRACE_RETURN_IF_ERROR(AddExtension(c, issuer, NID_subject_alt_name, san));
  GRACE_RETURN_IF_ERROR(AddExtension(c, issuer, NID_subject_key_identifier, "hash"));
  GRACE_RETURN_IF_ERROR(AddExtension(c, issuer, NID_authority_key_identifier, "keyid:always"));
  if (X509_sign(c, keys_->key.get(), EVP_sha256()) == 0) return Fail("signing the certificate for " + request.common_name);
  PemPair pem;
  GRACE_ASSIGN_OR_RETURN(pem.certificate, CertificatePem(c));
  GRACE_ASSIGN_OR_RETURN(pem.private_key, KeyPem(key.get()));
  return pem;
}

Status CheckCertificates(const std::string& pem, const std::string& what) {
  auto cert = ReadCertificate(pem);
  if (!cert.ok()) return cert.status().WithContext(what);
  return Status::Ok();
}

Status CheckKeyPair(const std::string& cert_pem, const std::string& key_pem, const std::string& what) {
  auto cert = ReadCertificate(cert_pem);
  if (!cert.ok()) return cert.status().WithContext(what);
  auto key = ReadKey(key_pem);
  if (!key.ok()) return key.status().WithContext(what);
  if (X509_check_private_key(cert->get(), key->get()) != 1) {
    ERR_clear_error();
    return InvalidArgument(what + ": the private key does not belong to the certificate");
  }
  return Status::Ok();
}

StatusOr<std::vector<std::string>> SubjectAltNames(const std::string& pem) {
  GRACE_ASSIGN_OR_RETURN(X509Ptr cert, ReadCertificate(pem));
  std::vector<std::string> names;
  auto* sans = static_cast<GENERAL_NAMES*>(X509_get_ext_d2i(cert.get(), NID_subject_alt_name, nullptr, nullptr));
  if (sans == nullptr) return names;
  for (int i = 0; i < sk_GENERAL_NAME_num(sans); ++i) {
    const GENERAL_NAME* name = sk_GENERAL_NAME_value(sans, i);
    if (name->type == GEN_DNS || name->type == GEN_URI) {
      const ASN1_IA5STRING* s = name->type == GEN_DNS ? name->d.dNSName : name->d.uniformResourceIdentifier;
      names.emplace_back(reinterpret_cast<const char*>(ASN1_STRING_get0_data(s)), ASN1_STRING_length(s));
    } else if (name->type == GEN_IPADD) {
      char text[64] = {};
      const int len = ASN1_STRING_length(name->d.iPAddress);
      const int family = len == 4 ? AF_INET : AF_INET6;
      if ((len == 4 || len == 16) && inet_ntop(family, ASN1_STRING_get0_data(name->d.iPAddress), text, sizeof text)) {
        names.emplace_back(text);
      }
    }
  }
  GENERAL_NAMES_free(sans);
  return names;
}

}  // namespace grace::security
