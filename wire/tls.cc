#include "wire/tls.h"

#include <openssl/bio.h>
#include <openssl/err.h>
#include <openssl/evp.h>
#include <openssl/pem.h>
#include <openssl/x509.h>

#include <cerrno>
#include <cstring>
#include <fstream>
#include <memory>
#include <sstream>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"

namespace umwelt::wire {
namespace {

struct BioFree {
  void operator()(BIO* b) const { BIO_free(b); }
};
struct X509Free {
  void operator()(X509* x) const { X509_free(x); }
};
struct KeyFree {
  void operator()(EVP_PKEY* k) const { EVP_PKEY_free(k); }
};
using Bio = std::unique_ptr<BIO, BioFree>;
using Cert = std::unique_ptr<X509, X509Free>;
using Key = std::unique_ptr<EVP_PKEY, KeyFree>;

absl::Status FileError(absl::string_view flag, const std::string& path,
                       absl::string_view what) {
  return absl::InvalidArgumentError(absl::StrCat(flag, " ", path, ": ", what));
}

absl::StatusOr<std::string> ReadFile(absl::string_view flag,
                                     const std::string& path) {
  if (path.empty()) return FileError(flag, "''", "no file named");
  std::ifstream in(path, std::ios::binary);
  if (!in) return FileError(flag, path, std::strerror(errno));
  std::ostringstream text;
  text << in.rdbuf();
  if (in.bad()) return FileError(flag, path, "read error");
  if (text.str().empty()) return FileError(flag, path, "the file is empty");
  return text.str();
}

Bio MemoryBio(const std::string& text) {
  return Bio(BIO_new_mem_buf(text.data(), static_cast<int>(text.size())));
}

// The first certificate of a PEM text; null when there is none.
Cert FirstCertificate(const std::string& pem) {
  Bio bio = MemoryBio(pem);
  Cert cert(PEM_read_bio_X509(bio.get(), nullptr, nullptr, nullptr));
  ERR_clear_error();
  return cert;
}

}  // namespace

absl::StatusOr<std::string> ReadCertificates(absl::string_view flag,
                                             const std::string& path) {
  auto pem = ReadFile(flag, path);
  if (!pem.ok()) return pem.status();
  if (FirstCertificate(*pem) == nullptr) {
    return FileError(flag, path,
                     "holds no PEM certificate (expected '-----BEGIN "
                     "CERTIFICATE-----')");
  }
  return pem;
}

absl::StatusOr<KeyPair> LoadKeyPair(absl::string_view cert_flag,
                                    const std::string& cert_path,
                                    absl::string_view key_flag,
                                    const std::string& key_path) {
  KeyPair pair;
  auto cert_pem = ReadCertificates(cert_flag, cert_path);
  if (!cert_pem.ok()) return cert_pem.status();
  pair.cert_chain = *std::move(cert_pem);
  auto key_pem = ReadFile(key_flag, key_path);
  if (!key_pem.ok()) return key_pem.status();
  pair.private_key = *std::move(key_pem);

  Bio bio = MemoryBio(pair.private_key);
  Key key(PEM_read_bio_PrivateKey(bio.get(), nullptr, nullptr, nullptr));
  ERR_clear_error();
  if (key == nullptr) {
    return FileError(key_flag, key_path,
                     "holds no unencrypted PEM private key (expected "
                     "'-----BEGIN PRIVATE KEY-----')");
  }
  Cert cert = FirstCertificate(pair.cert_chain);
  const int match = X509_check_private_key(cert.get(), key.get());
  ERR_clear_error();
  if (match != 1) {
    return FileError(key_flag, key_path,
                     absl::StrCat("is not the private key of the certificate "
                                  "in ",
                                  cert_flag, " ", cert_path));
  }
  return pair;
}

}  // namespace umwelt::wire
