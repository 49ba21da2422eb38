#!/usr/bin/env bash
# Makes the Debian 12 base images deploy/Dockerfile starts from
# (debian:bookworm and debian:bookworm-slim) on a machine that cannot pull
# them from an image registry: a minimal bookworm root made with
# debootstrap from this machine's own Debian mirror, imported into the
# local Docker daemon under both names. Images already present are left
# alone; on a machine that can pull, `docker pull debian:bookworm` and
# `docker pull debian:bookworm-slim` do the same and this script is not needed.
#
#   deploy/make-base-image.sh [MIRROR]
#
# MIRROR defaults to the first Debian archive in this machine's apt sources.
# Needs root (debootstrap) and debootstrap itself (apt-get install debootstrap).
set -euo pipefail

images=(debian:bookworm debian:bookworm-slim)
missing=()
for image in "${images[@]}"; do
  docker image inspect "$image" >/dev/null 2>&1 || missing+=("$image")
done
if [ ${#missing[@]} -eq 0 ]; then
  echo "make-base-image: ${images[*]} already present"
  exit 0
fi

if ! command -v debootstrap >/dev/null 2>&1; then
  cat >&2 <<EOF
make-base-image: ${missing[*]} not in the local Docker daemon, and debootstrap
is not installed to make it. Either pull the image(s) (docker pull ${missing[*]})
on a machine that reaches an image registry, or install debootstrap
(apt-get install debootstrap, or deploy/install-deps.sh --tests) and run this again.
EOF
  exit 1
fi
if [ "$(id -u)" -ne 0 ]; then
  echo "make-base-image: debootstrap needs root; run as root (or with sudo)" >&2
  exit 1
fi

# The Debian archive this machine installs from (deb822 .sources or
# one-line .list files), unless given.
mirror=${1:-}
if [ -z "$mirror" ]; then
  mirror=$(
    {
      grep -hsE '^URIs:' /etc/apt/sources.list.d/*.sources /etc/apt/sources.list 2>/dev/null |
        awk '{for (i = 2; i <= NF; i++) print $i}'
      grep -hsE '^deb ' /etc/apt/sources.list /etc/apt/sources.list.d/*.list 2>/dev/null |
        sed -E 's/^deb (\[[^]]*\] )?//' | awk '{print $1}'
    } | grep -E '/debian/?$' | head -n 1 || true
  )
fi
if [ -z "$mirror" ]; then
  echo "make-base-image: found no Debian archive (…/debian) in /etc/apt/sources*; give one: $0 MIRROR" >&2
  exit 1
fi
security=$(
  grep -hsE '^URIs:|^deb ' /etc/apt/sources.list.d/*.sources /etc/apt/sources.list /etc/apt/sources.list.d/*.list 2>/dev/null |
    grep -oE '[a-z]+://[^ ]+/debian-security/?' | head -n 1 || true
)

root=$(mktemp -d "${TMPDIR:-/tmp}/umwelt-base.XXXXXX")
trap 'rm -rf "$root"' EXIT
echo "make-base-image: debootstrap --variant=minbase bookworm from $mirror (a few minutes)"
if ! debootstrap --variant=minbase bookworm "$root" "$mirror" >"$root.log" 2>&1; then
  tail -n 20 "$root.log" >&2
  echo "make-base-image: debootstrap failed (log above, full log in $root.log)" >&2
  exit 1
fi
rm -f "$root.log"
# The same apt sources as Debian's own images: the release, its updates
# and, where this machine has it, the security archive.
rm -f "$root/etc/apt/sources.list"
{
  printf 'Types: deb\nURIs: %s\nSuites: bookworm bookworm-updates\nComponents: main\n' "$mirror"
  printf 'Signed-By: /usr/share/keyrings/debian-archive-keyring.gpg\n'
  if [ -n "$security" ]; then
    printf '\nTypes: deb\nURIs: %s\nSuites: bookworm-security\nComponents: main\n' "$security"
    printf 'Signed-By: /usr/share/keyrings/debian-archive-keyring.gpg\n'
  fi
} >"$root/etc/apt/sources.list.d/debian.sources"
# As in Debian's images: no package lists or downloaded packages kept.
rm -rf "$root"/var/lib/apt/lists/* "$root"/var/cache/apt/archives/*.deb "$root"/var/log/*.log

first=${missing[0]}
tar --numeric-owner -C "$root" -c . |
  docker import --change 'CMD ["bash"]' --message "debootstrap minbase bookworm ($mirror)" - "$first" >/dev/null
for image in "${missing[@]:1}"; do docker tag "$first" "$image"; done
echo "make-base-image: made ${missing[*]} ($(docker image inspect -f '{{.Size}}' "$first" | awk '{printf "%.0f MB", $1 / 1e6}'))"
