// Credentials without gRPC: digests, the client table, the permission table
// and the private CA (certificates checked with OpenSSL's own verifier).
#include <openssl/pem.h>
#include <openssl/x509.h>
#include <openssl/x509_vfy.h>
#include <openssl/x509v3.h>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "common/security/certificates.h"
#include "common/security/client_table.h"
#include "common/security/digest.h"
#include "common/security/permissions.h"
#include "common/security/stack_credentials.h"

#include <sys/stat.h>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>

namespace grace::security {
namespace {

using ::testing::HasSubstr;
using ::testing::UnorderedElementsAre;

TEST(Digest, Sha256MatchesKnownVector) {
  EXPECT_EQ(Sha256Hex("abc"), "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
  auto parsed = ParseSha256Hex("BA7816BF8F01CFEA414140DE5DAE2223B00361A396177A9CB410FF61F20015AD");
  ASSERT_TRUE(parsed.ok());
  EXPECT_EQ(*parsed, Sha256("abc"));
  EXPECT_FALSE(ParseSha256Hex("abc").ok());
  EXPECT_FALSE(ParseSha256Hex(std::string(64, 'g')).ok());
}

TEST(Digest, ConstantTimeEqualsComparesContentAndSize) {
  const Sha256Digest a = Sha256("a"), b = Sha256("b");
  EXPECT_TRUE(ConstantTimeEquals(a, a));
  EXPECT_FALSE(ConstantTimeEquals(a, b));
  EXPECT_FALSE(ConstantTimeEquals(std::span<const uint8_t>(a).first(31), a));
}

TEST(Digest, RandomTokensAreUrlSafeAndDistinct) {
  auto t1 = RandomToken(), t2 = RandomToken();
  ASSERT_TRUE(t1.ok() && t2.ok());
  EXPECT_EQ(t1->size(), 43u);
  EXPECT_NE(*t1, *t2);
  EXPECT_EQ(t1->find_first_not_of("ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789-_"), std::string::npos);
  EXPECT_FALSE(RandomToken(4).ok());
}

TEST(Permissions, ParseAndPrint) {
  auto set = PermissionSet::Parse("explain,assess");
  ASSERT_TRUE(set.ok());
  EXPECT_EQ(set->ToString(), "assess,explain");
  EXPECT_TRUE(set->Has(Permission::kAssess));
  EXPECT_FALSE(set->Has(Permission::kAdmin));
  auto bad = PermissionSet::Parse("assess,root");
  ASSERT_FALSE(bad.ok());
  EXPECT_THAT(bad.status().message(), HasSubstr("'root'"));
  EXPECT_FALSE(PermissionSet::Parse("").ok());
}

TEST(Permissions, EveryServedMethodHasARuleAndUnknownOnesAreDenied) {
  auto needs = [](std::string_view method, Permission p) {
    const MethodRule r = RuleFor(method);
    return r.access == Access::kPermission && r.any_of.Has(p);
  };
  EXPECT_EQ(RuleFor("/grpc.health.v1.Health/Check").access, Access::kOpen);
  EXPECT_EQ(RuleFor("/grpc.health.v1.Health/Watch").access, Access::kOpen);
  EXPECT_EQ(RuleFor("/grpc.reflection.v1alpha.ServerReflection/ServerReflectionInfo").access, Access::kAuthenticated);
  for (auto m : {"Assess", "AssessBatch", "AssessStream"}) {
    EXPECT_TRUE(needs(std::string("/grace.v1.OrchestratorService/") + m, Permission::kAssess)) << m;
  }
  EXPECT_TRUE(needs("/grace.v1.OrchestratorService/Explain", Permission::kExplain));
  EXPECT_FALSE(needs("/grace.v1.OrchestratorService/Explain", Permission::kAssess));
  EXPECT_EQ(RuleFor("/grace.v1.OrchestratorService/GetModelInfo").access, Access::kAuthenticated);
  for (auto m : {"/grace.v1.GateService/Classify", "/grace.v1.LlmService/Score", "/grace.v1.LlmService/LabelExplanation",
                 "/grace.v1.AutoencoderService/Correct", "/grace.v1.AutoencoderService/Explain"}) {
    EXPECT_TRUE(needs(m, Permission::kInternal)) << m;
    EXPECT_FALSE(needs(m, Permission::kAdmin)) << m;
    EXPECT_FALSE(needs(m, Permission::kAssess)) << m;
  }
  EXPECT_TRUE(needs("/grace.v1.LlmService/GetCacheStats", Permission::kAdmin));
  EXPECT_EQ(RuleFor("/grace.v1.OrchestratorService/DropTables").access, Access::kDenied);
  EXPECT_EQ(RuleFor("/other.Service/Method").access, Access::kDenied);
  EXPECT_EQ(RuleFor("").access, Access::kDenied);
  EXPECT_EQ(RuleFor("no-slash").access, Access::kDenied);
}

TEST(ClientTable, FindsClientsByTokenAndCertificateName) {
  const std::string text = "# comment\n" + TokenLine("robot-1", "secret-one", *PermissionSet::Parse("assess")) +
                           "\n  " + TokenLine("robot-1", "secret-two", *PermissionSet::Parse("explain")) +
                           SanLine("orchestrator", "grace-orchestrator", *PermissionSet::Parse("internal"));
  auto table = ClientTable::Parse(text, "tokens.txt");
  ASSERT_TRUE(table.ok()) << table.status().ToString();
  EXPECT_EQ(table->size(), 2u);
  const Client* c = table->FindByToken("secret-two");
  ASSERT_NE(c, nullptr);
  EXPECT_EQ(c->id, "robot-1");
  EXPECT_EQ(c->permissions.ToString(), "assess,explain");
  EXPECT_EQ(table->FindByToken("secret-three"), nullptr);
  EXPECT_EQ(table->FindByToken(""), nullptr);
  const Client* o = table->FindBySan("grace-orchestrator");
  ASSERT_NE(o, nullptr);
  EXPECT_EQ(o->permissions.ToString(), "internal");
  EXPECT_EQ(table->FindBySan("grace-gate"), nullptr);
  // The file never holds the token itself.
  EXPECT_EQ(text.find("secret-one"), std::string::npos);
}

TEST(ClientTable, ErrorsNameFileAndLineAndNeverEchoDigests) {
  const std::string digest = Sha256Hex("x");
  struct Case {
    std::string text, expected;
  } cases[] = {
      {"a sha256:" + digest, "tokens.txt:1: expected 'client-id credential permissions', found 2 fields"},
      {"\n\nbad/id sha256:" + digest + " assess", "tokens.txt:3: client id"},
      {"a sha256:1234 assess", "tokens.txt:1: sha256: a SHA-256 digest has 64 hex digits"},
      {"a password:x assess", "tokens.txt:1: credential must be"},
      {"a sha256:" + digest + " assess,root", "tokens.txt:1: unknown permission 'root'"},
      {"a sha256:" + digest + " assess\nb sha256:" + digest + " explain", "tokens.txt:2: this token is already listed for client 'a'"},
  };
  for (const Case& c : cases) {
    auto table = ClientTable::Parse(c.text, "tokens.txt");
    ASSERT_FALSE(table.ok()) << c.text;
    EXPECT_EQ(table.status().code(), StatusCode::kInvalidArgument);
    EXPECT_THAT(table.status().message(), HasSubstr(c.expected));
    EXPECT_EQ(table.status().message().find(digest), std::string::npos) << table.status().message();
  }
  EXPECT_EQ(ClientTable::Load("/nonexistent/tokens").status().code(), StatusCode::kNotFound);
}

X509* ReadCert(const std::string& pem) {
  BIO* bio = BIO_new_mem_buf(pem.data(), static_cast<int>(pem.size()));
  X509* cert = PEM_read_bio_X509(bio, nullptr, nullptr, nullptr);
  BIO_free(bio);
  return cert;
}

// OpenSSL's own chain verification, with the purpose a TLS peer checks.
bool Verifies(const std::string& ca_pem, const std::string& cert_pem, int purpose) {
  X509* ca = ReadCert(ca_pem);
  X509* cert = ReadCert(cert_pem);
  X509_STORE* store = X509_STORE_new();
  X509_STORE_add_cert(store, ca);
  X509_STORE_CTX* ctx = X509_STORE_CTX_new();
  X509_STORE_CTX_init(ctx, store, cert, nullptr);
  X509_STORE_CTX_set_purpose(ctx, purpose);
  const bool ok = X509_verify_cert(ctx) == 1;
  X509_STORE_CTX_free(ctx);
  X509_STORE_free(store);
  X509_free(cert);
  X509_free(ca);
  return ok;
}

TEST(Certificates, IssuedCertificatesVerifyAgainstTheirCaOnly) {
  auto ca = CertificateAuthority::Create("GRACE test CA", 2);
  auto other = CertificateAuthority::Create("another CA", 2);
  ASSERT_TRUE(ca.ok() && other.ok());
  auto server = ca->Issue({.common_name = "grace-gate",
                           .dns_names = {"localhost", "grace-gate"},
                           .ip_addresses = {"127.0.0.1"},
                           .server = true,
                           .days = 2});
  ASSERT_TRUE(server.ok()) << server.status().ToString();
  auto client = ca->Issue({.common_name = "robot", .dns_names = {"robot"}, .client = true, .days = 2});
  ASSERT_TRUE(client.ok());
  EXPECT_TRUE(Verifies(ca->pem().certificate, server->certificate, X509_PURPOSE_SSL_SERVER));
  EXPECT_TRUE(Verifies(ca->pem().certificate, client->certificate, X509_PURPOSE_SSL_CLIENT));
  EXPECT_FALSE(Verifies(ca->pem().certificate, client->certificate, X509_PURPOSE_SSL_SERVER));
  EXPECT_FALSE(Verifies(other->pem().certificate, server->certificate, X509_PURPOSE_SSL_SERVER));
  auto names = SubjectAltNames(server->certificate);
  ASSERT_TRUE(names.ok());
  EXPECT_THAT(*names, UnorderedElementsAre("localhost", "grace-gate", "127.0.0.1"));
  EXPECT_TRUE(CheckKeyPair(server->certificate, server->private_key, "server").ok());
  const Status mismatch = CheckKeyPair(server->certificate, client->private_key, "--tls-cert / --tls-key");
  EXPECT_EQ(mismatch.code(), StatusCode::kInvalidArgument);
  EXPECT_THAT(mismatch.message(), HasSubstr("does not belong"));
  EXPECT_FALSE(CheckCertificates("not a pem", "--tls-ca").ok());
  // A CA reloaded from its PEM issues certificates that verify the same way.
  auto reloaded = CertificateAuthority::FromPem(ca->pem());
  ASSERT_TRUE(reloaded.ok()) << reloaded.status().ToString();
  auto again = reloaded->Issue({.common_name = "x", .dns_names = {"x"}, .server = true, .days = 2});
  ASSERT_TRUE(again.ok());
  EXPECT_TRUE(Verifies(ca->pem().certificate, again->certificate, X509_PURPOSE_SSL_SERVER));
  EXPECT_FALSE(CertificateAuthority::FromPem(*server).ok());  // not a CA
  EXPECT_FALSE(ca->Issue({.common_name = "y", .ip_addresses = {"not-an-ip"}, .server = true}).ok());
}

std::string ReadAll(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream text;
  text << in.rdbuf();
  return text.str();
}

TEST(StackCredentials, WritesAConsistentSetAndKeepsAnExistingOne) {
  const std::string dir =
      (std::filesystem::temp_directory_path() / ("grace-stack-creds-" + std::to_string(std::random_device()()))).string();
  auto paths = WriteStackCredentials({.dir = dir, .days = 2, .extra_dns = {"robots.example"}, .tokens = true});
  ASSERT_TRUE(paths.ok()) << paths.status().ToString();
  const std::string ca = ReadAll(paths->ca);
  for (const char* s : kStackServices) {
    const std::string cert = ReadAll(paths->Cert(s));
    EXPECT_TRUE(Verifies(ca, cert, X509_PURPOSE_SSL_SERVER)) << s;
    EXPECT_TRUE(CheckKeyPair(cert, ReadAll(paths->Key(s)), s).ok()) << s;
    auto names = SubjectAltNames(cert);
    ASSERT_TRUE(names.ok());
    EXPECT_THAT(*names, ::testing::IsSupersetOf({std::string("localhost"), std::string("127.0.0.1"),
                                                 "grace-" + std::string(s) + ".grace.svc.cluster.local",
                                                 std::string("robots.example")}));
    struct stat st {};
    ASSERT_EQ(stat(paths->Key(s).c_str(), &st), 0);
    EXPECT_EQ(st.st_mode & 0777, 0600u) << s;
  }
  EXPECT_TRUE(Verifies(ca, ReadAll(paths->Cert("orchestrator")), X509_PURPOSE_SSL_CLIENT));
  EXPECT_FALSE(Verifies(ca, ReadAll(paths->Cert("gate")), X509_PURPOSE_SSL_CLIENT));
  EXPECT_TRUE(Verifies(ca, ReadAll(paths->client_cert), X509_PURPOSE_SSL_CLIENT));
  // The token table knows the tokens by digest and the orchestrator by name.
  auto table = ClientTable::Load(paths->tokens);
  ASSERT_TRUE(table.ok()) << table.status().ToString();
  std::string client_token = ReadAll(paths->client_token);
  client_token.pop_back();
  const Client* client = table->FindByToken(client_token);
  ASSERT_NE(client, nullptr);
  EXPECT_EQ(client->permissions.ToString(), "assess,explain");
  EXPECT_EQ(ReadAll(paths->tokens).find(client_token), std::string::npos);
  ASSERT_NE(table->FindBySan(kOrchestratorIdentity), nullptr);
  EXPECT_EQ(table->FindBySan(kOrchestratorIdentity)->permissions.ToString(), "internal");
  // Run again: nothing is replaced.
  auto again = WriteStackCredentials({.dir = dir, .days = 2, .tokens = true});
  ASSERT_TRUE(again.ok());
  EXPECT_EQ(ReadAll(paths->ca), ca);
  // An incomplete set is refused rather than mixed with a new CA.
  std::filesystem::remove(paths->Key("gate"));
  EXPECT_EQ(WriteStackCredentials({.dir = dir, .days = 2}).status().code(), StatusCode::kFailedPrecondition);
  EXPECT_TRUE(WriteStackCredentials({.dir = dir, .days = 2, .overwrite = true}).ok());
  EXPECT_NE(ReadAll(paths->ca), ca);
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace grace::security
