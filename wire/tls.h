// PEM files for TLS: reading and checking them before gRPC sees them, so
// that a wrong file is reported by name instead of as a failed handshake.
// Used by umwelt-server (--tls-cert, --tls-key, --tls-client-ca) and by
// every client (--tls-ca, --tls-cert, --tls-key). Pure functions apart
// from reading the files; safe from any thread.
//
//   auto pair = wire::LoadKeyPair("--tls-cert", cert_path, "--tls-key",
//                                 key_path);
//   if (!pair.ok()) return pair.status();  // "--tls-key server.key: …"
#ifndef UMWELT_WIRE_TLS_H_
#define UMWELT_WIRE_TLS_H_

#include <string>

#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"

namespace umwelt::wire {

// A certificate chain and its private key, both PEM.
struct KeyPair {
  std::string cert_chain;
  std::string private_key;
};

// The PEM text of `path`, which must hold at least one certificate (a CA
// bundle or a certificate chain). INVALID_ARGUMENT naming `flag` and the
// file when it cannot be read or holds no parsable certificate.
absl::StatusOr<std::string> ReadCertificates(absl::string_view flag,
                                             const std::string& path);

// The certificate chain of `cert_path` and the private key of `key_path`.
// INVALID_ARGUMENT naming the flag and the file when a file cannot be read,
// holds no certificate or no private key, or when the key is not the
// certificate's.
absl::StatusOr<KeyPair> LoadKeyPair(absl::string_view cert_flag,
                                    const std::string& cert_path,
                                    absl::string_view key_flag,
                                    const std::string& key_path);

}  // namespace umwelt::wire

#endif  // UMWELT_WIRE_TLS_H_
