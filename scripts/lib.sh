# lib.sh - shell functions shared by scripts/demo, scripts/test and .ci/run (source it, don't run it).
# shellcheck shell=bash
#
#   ensure_packages   install every Debian package of scripts/packages.txt that
#                     is missing (apt-get update once, then install); silent
#                     when nothing is missing.  Needs root (or sudo).
#   build_granflow    meson setup (or --reconfigure) build/ as a release build,
#                     then ninja -C build.

GF_ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
GF_APT_UPDATED="${GF_APT_UPDATED:-0}"

# Package names of scripts/packages.txt: one per line, '#' starts a comment.
gf_package_list() {
	sed -e 's/#.*//' -e 's/^[[:space:]]*//' -e 's/[[:space:]]*$//' \
		"$GF_ROOT/scripts/packages.txt" | grep -v '^$' || true
}

# True if dpkg says package $1 is installed (not merely known or removed).
gf_package_installed() {
	dpkg -s "$1" 2>/dev/null | grep -q '^Status: install ok installed$'
}

ensure_packages() {
	local missing=() pkg sudo=()

	while IFS= read -r pkg; do
		gf_package_installed "$pkg" || missing+=("$pkg")
	done < <(gf_package_list)
	[ "${#missing[@]}" -eq 0 ] && return 0

	if [ "$(id -u)" -ne 0 ]; then
		if command -v sudo >/dev/null 2>&1; then
			sudo=(sudo --preserve-env=DEBIAN_FRONTEND)
		else
			echo "ensure_packages: missing ${missing[*]}; run as root to install them" >&2
			return 1
		fi
	fi
	export DEBIAN_FRONTEND=noninteractive
	echo "ensure_packages: installing ${missing[*]}" >&2
	if [ "$GF_APT_UPDATED" != 1 ]; then
		"${sudo[@]}" apt-get update -qq || return 1
		GF_APT_UPDATED=1
	fi
	"${sudo[@]}" apt-get install -y -qq --no-install-recommends \
		-o Dpkg::Use-Pty=0 "${missing[@]}" >/dev/null || return 1
}

build_granflow() {
	(
		cd "$GF_ROOT" || exit 1
		if [ -f build/meson-private/coredata.dat ]; then
			meson setup --reconfigure build --buildtype=release >/dev/null || exit 1
		else
			meson setup build --buildtype=release || exit 1
		fi
		ninja -C build
	)
}
