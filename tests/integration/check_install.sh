#!/usr/bin/env bash
# Installs a built simffd tree into a temporary prefix (removed afterwards) and checks what
# a user gets there: bin/simffd (when the CLI was built), the headers with the generated
# export headers, the libraries, the CMake package, and simffd.pc, which must compile and
# link tests/integration/pkgconfig_consumer.cpp. For a shared build it also checks that
# nothing but the public API is exported (no simffd::*detail* or ::Impl:: symbols).
#   usage: check_install.sh BUILD_DIR [CXX [CXXFLAGS]]
# CXXFLAGS: the build's own flags (a sanitizer build's consumer needs its -fsanitize=...).
set -euo pipefail
build="$(cd "$1" && pwd)"
cxx="${2:-c++}"
read -r -a cxxflags <<< "${3:-}"
here="$(cd "$(dirname "$0")" && pwd)"
fail() { echo "check_install: $*" >&2; exit 1; }

work="$(mktemp -d "${TMPDIR:-/tmp}/simffd_install_XXXXXX")"
trap 'rm -rf "$work"' EXIT
prefix="$work/prefix"
cmake --install "$build" --prefix "$prefix" >/dev/null

for header in simffd.hpp export.hpp deformer.hpp error.hpp; do
    test -f "$prefix/include/simffd/$header" || fail "include/simffd/$header not installed"
done
test ! -e "$prefix/include/simffd/detail" || fail "include/simffd/detail must not be installed"
pc="$(find "$prefix" -name simffd.pc)"
test -n "$pc" || fail "simffd.pc not installed"
libdir="$(dirname "$(dirname "$pc")")"
test -f "$libdir/cmake/simffd/simffdConfig.cmake" || fail "CMake package not installed in $libdir/cmake/simffd"
ls "$libdir"/libsimffd_core.* >/dev/null 2>&1 || fail "libsimffd_core not installed in $libdir"

export PKG_CONFIG_PATH="$(dirname "$pc")"
flags="$(pkg-config --cflags --libs simffd)" || fail "pkg-config --cflags --libs simffd failed"
echo "pkg-config --cflags --libs simffd: $flags"
defines=()
if pkg-config --print-requires simffd | grep -q '^vulkan'; then
    test -f "$prefix/include/simffd/vulkan.hpp" || fail "include/simffd/vulkan.hpp not installed"
    test -f "$prefix/include/simffd/vulkan_export.hpp" || fail "include/simffd/vulkan_export.hpp not installed"
    defines+=(-DSIMFFD_CONSUMER_VULKAN)
fi
# shellcheck disable=SC2086  # the flags are words
"$cxx" -std=c++20 "${cxxflags[@]}" "${defines[@]}" "$here/pkgconfig_consumer.cpp" -o "$work/consumer" $flags -Wl,-rpath,"$libdir"
"$work/consumer"

for lib in "$libdir"/libsimffd_*.so; do
    [ -e "$lib" ] || continue
    # Vague-linkage symbols (V/W/u) of std:: templates instantiated on internal types (a
    # std::thread's state for the thread pool) are the standard library's, not simffd's API.
    leaked="$(nm -DC --defined-only "$lib" | grep -vE ' [VWu] (typeinfo|typeinfo name|vtable) for std::' \
              | grep -E 'simffd::(vk::)?detail::|::Impl::' || true)"
    test -z "$leaked" || fail "$(basename "$lib") exports internals:"$'\n'"$leaked"
done

if [ -e "$build/simffd" ]; then
    test -x "$prefix/bin/simffd" || fail "bin/simffd not installed"
    if readelf -d "$prefix/bin/simffd" | grep -F "$build" >/dev/null; then
        fail "bin/simffd's RUNPATH points into the build tree"
    fi
    "$prefix/bin/simffd" --version
    # The installed CLI runs from the prefix (a shared build finds its libraries by RPATH).
    "$prefix/bin/simffd" run match --backend cpu --no-render -q --frames 1 --vertices 200 --out "$work/run"
    test -s "$work/run/summary.json" || fail "the installed CLI wrote no summary.json"
fi
echo "check_install: ok ($prefix)"
