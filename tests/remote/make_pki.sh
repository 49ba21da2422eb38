#!/usr/bin/env bash
# Makes a throw-away PKI for the TLS tests with openssl: two CAs, a server
# certificate for localhost, 127.0.0.1 and any further IP addresses given,
# and client certificates signed by each CA. Valid for one day.
#
#   make_pki.sh DIR [IP...]
#
# DIR gets ca.crt ca.key other-ca.crt other-ca.key server.crt server.key
# client.crt client.key other-client.crt other-client.key.
set -euo pipefail
if [ $# -lt 1 ]; then
  echo "usage: make_pki.sh DIR [IP...]" >&2
  exit 2
fi
dir=$1
shift
mkdir -p "$dir"
cd "$dir"

san="DNS:localhost,IP:127.0.0.1"
for ip in "$@"; do san="$san,IP:$ip"; done

key() { openssl genpkey -algorithm EC -pkeyopt ec_paramgen_curve:prime256v1 -out "$1" 2>/dev/null; }

ca() {  # NAME CN
  key "$1.key"
  openssl req -x509 -new -key "$1.key" -out "$1.crt" -days 1 -subj "/CN=$2" \
    -addext "basicConstraints=critical,CA:TRUE" -addext "keyUsage=critical,keyCertSign,cRLSign" 2>/dev/null
}

leaf() {  # NAME CA CN EXTENSIONS
  key "$1.key"
  openssl req -new -key "$1.key" -out "$1.csr" -subj "/CN=$3" 2>/dev/null
  printf '%s\n' "$4" > "$1.ext"
  openssl x509 -req -in "$1.csr" -CA "$2.crt" -CAkey "$2.key" -CAcreateserial \
    -out "$1.crt" -days 1 -extfile "$1.ext" 2>/dev/null
  rm -f "$1.csr" "$1.ext"
}

ca ca "umwelt test CA"
ca other-ca "another test CA"
leaf server ca localhost "subjectAltName=$san
extendedKeyUsage=serverAuth"
leaf client ca "umwelt test client" "extendedKeyUsage=clientAuth"
leaf other-client other-ca "a stranger" "extendedKeyUsage=clientAuth"
