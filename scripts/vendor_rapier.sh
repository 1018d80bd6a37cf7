#!/usr/bin/env bash
# Re-creates vendor/rapier3d-f64/ (used through [patch.crates-io] in Cargo.toml) from the
# pristine rapier3d-f64 release and applies vendor/patches/*.patch to it, in name order.
# Stops with an error on the first patch that does not apply as it is (no fuzz, no partial
# application). See vendor/README.md.
#
#   scripts/vendor_rapier.sh [--check] [VERSION]
#
#   VERSION   the release to vendor (default: the one vendor/README.md names, 0.36.1). For a
#             new release, run it with the new version: it fetches that release with cargo and
#             tries the patches on it; then update Cargo.toml's version if needed and the
#             README, and rename the patches once they are re-made for that release.
#   --check   build the tree in a temporary folder and compare it with vendor/rapier3d-f64/
#             instead of replacing it (exit status 1 and the differences on any mismatch).
#
# The pristine release comes from cargo's registry cache (~/.cargo/registry/cache/*/
# rapier3d-f64-VERSION.crate, checked by cargo against the registry index when downloaded);
# when it is not there, `cargo fetch` on a throw-away manifest that depends on exactly that
# version downloads it.
set -euo pipefail

CRATE=rapier3d-f64
DEFAULT_VERSION=0.36.1
# The sha256 of the .crate file of the releases these patches were made against (the
# `checksum` Cargo.lock had for it).
declare -A SHA256=(
  [0.36.1]=f4588855e9c5451702147b5c6ddff4d93887f1e59c9504b6ac3571818f6ec3d2
)

ROOT="$(cd "$(dirname "$0")/.." && pwd)"
VENDOR="$ROOT/vendor/$CRATE"
PATCHES="$ROOT/vendor/patches"

check=false
version="$DEFAULT_VERSION"
for arg in "$@"; do
  case "$arg" in
    --check) check=true ;;
    -h|--help) sed -n '2,21p' "$0" | sed 's/^# \{0,1\}//'; exit 0 ;;
    -*) echo "vendor_rapier.sh: unknown option $arg" >&2; exit 2 ;;
    *) version="$arg" ;;
  esac
done

die() { echo "vendor_rapier.sh: $*" >&2; exit 1; }

work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT

# 1. The pristine .crate file.
cargo_home="${CARGO_HOME:-$HOME/.cargo}"
find_crate() {
  find "$cargo_home/registry/cache" -name "$CRATE-$version.crate" -print -quit 2>/dev/null || true
}
crate_file="$(find_crate)"
if [ -z "$crate_file" ]; then
  echo "fetching $CRATE $version with cargo" >&2
  mkdir -p "$work/fetch/src"
  cat >"$work/fetch/Cargo.toml" <<EOF
[package]
name = "vendor-rapier-fetch"
version = "0.0.0"
edition = "2021"

[dependencies]
$CRATE = "=$version"
EOF
  : >"$work/fetch/src/lib.rs"
  (cd "$work/fetch" && cargo fetch --quiet) || die "cargo fetch of $CRATE $version failed"
  crate_file="$(find_crate)"
  [ -n "$crate_file" ] || die "$CRATE-$version.crate not found in $cargo_home/registry/cache after cargo fetch"
fi
sum="$(sha256sum "$crate_file" | cut -d' ' -f1)"
if [ -n "${SHA256[$version]:-}" ]; then
  [ "$sum" = "${SHA256[$version]}" ] ||
    die "$crate_file: sha256 $sum, expected ${SHA256[$version]} (a corrupted or different file)"
fi
echo "pristine: $crate_file (sha256 $sum)" >&2

# 2. Unpack it and apply the patches, each one whole or not at all.
mkdir "$work/unpack"
tar -xzf "$crate_file" -C "$work/unpack"
tree="$work/unpack/$CRATE-$version"
[ -f "$tree/Cargo.toml" ] || die "$crate_file has no $CRATE-$version/Cargo.toml"

shopt -s nullglob
patches=("$PATCHES"/*.patch)
[ "${#patches[@]}" -gt 0 ] || die "no patches in $PATCHES"
for p in "${patches[@]}"; do
  # Outside any git repository, `git apply` patches plain files like patch(1), but refuses a
  # patch with any hunk that does not match exactly (line offsets allowed, no fuzz).
  if ! (cd "$tree" && env -u GIT_DIR -u GIT_WORK_TREE git apply --verbose "$p") >"$work/apply.log" 2>&1; then
    cat "$work/apply.log" >&2
    die "$(basename "$p") does not apply to $CRATE $version: re-make it against that release"
  fi
  echo "applied $(basename "$p")" >&2
done

# 3. Compare with, or replace, the vendored crate.
if $check; then
  if diff -r "$tree" "$VENDOR" >"$work/diff.log"; then
    echo "vendor/$CRATE is $CRATE $version with the ${#patches[@]} patches applied" >&2
  else
    cat "$work/diff.log" >&2
    die "vendor/$CRATE differs from $CRATE $version with the patches applied"
  fi
else
  rm -rf "$VENDOR"
  mkdir -p "$(dirname "$VENDOR")"
  cp -a "$tree" "$VENDOR"
  echo "vendor/$CRATE: $CRATE $version with ${#patches[@]} patches" >&2
fi
