#!/usr/bin/env bash
# Certificates for `sge bridge` over TLS (docs/hosts.md, "Security"): a
# certificate authority, and one certificate per NAME signed by it.
#
#   make-certs.sh DIR NAME...
#
# writes DIR/ca.pem (give it to every bridge: --tls-ca), DIR/ca.key (keep it
# off the robots: it signs new certificates), and per NAME DIR/NAME.pem and
# DIR/NAME.key (one bridge's --tls-cert and --tls-key). A NAME's certificate
# is valid for the host name NAME, localhost and 127.0.0.1, as a server and
# as a client (mutual TLS), for DAYS days (env, default 365). EC P-256 keys.
# Needs the openssl command (Debian: openssl).
set -euo pipefail
if [ $# -lt 2 ]; then
  echo "usage: $0 DIR NAME..." >&2
  exit 2
fi
dir=$1
shift
days=${DAYS:-365}
umask 077
mkdir -p "$dir"
ca_conf="$dir/.ca.cnf"
printf '%s\n' '[req]' 'distinguished_name = dn' 'x509_extensions = ca' '[dn]' '[ca]' \
  'basicConstraints = critical, CA:TRUE' 'keyUsage = critical, keyCertSign, cRLSign' \
  'subjectKeyIdentifier = hash' >"$ca_conf"
openssl req -x509 -config "$ca_conf" -newkey ec -pkeyopt ec_paramgen_curve:prime256v1 -noenc \
  -days "$days" -subj "/CN=sge-bridge-ca" -keyout "$dir/ca.key" -out "$dir/ca.pem" 2>/dev/null
for name in "$@"; do
  ext="$dir/.$name.ext"
  printf '%s\n' "subjectAltName = DNS:$name, DNS:localhost, IP:127.0.0.1" \
    'basicConstraints = critical, CA:FALSE' 'keyUsage = critical, digitalSignature' \
    'extendedKeyUsage = serverAuth, clientAuth' >"$ext"
  openssl req -config "$ca_conf" -newkey ec -pkeyopt ec_paramgen_curve:prime256v1 -noenc \
    -subj "/CN=$name" -keyout "$dir/$name.key" -out "$dir/.$name.csr" 2>/dev/null
  openssl x509 -req -in "$dir/.$name.csr" -CA "$dir/ca.pem" -CAkey "$dir/ca.key" \
    -CAcreateserial -days "$days" -extfile "$ext" -out "$dir/$name.pem" 2>/dev/null
  rm -f "$dir/.$name.csr" "$ext"
done
rm -f "$ca_conf" "$dir/ca.srl"
# Certificates are public, keys are not (umask 077 above).
chmod 644 "$dir/ca.pem"
for name in "$@"; do chmod 644 "$dir/$name.pem"; done
echo "$dir: ca.pem, ca.key; $*: NAME.pem, NAME.key"
