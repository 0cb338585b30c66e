#!/usr/bin/env bash
# System libraries synthglass uses when they can be had: libLLVM 19 for Mitsuba's fast
# llvm_ad_rgb variant. Without it synthglass still runs (scalar_rgb, 3-4x slower) and says so.
set -u
# Either place is enough (`ls` of both would fail when one of them is missing).
for found in /usr/lib/*/libLLVM-19.so* /usr/lib/llvm-19/lib/libLLVM*.so*; do
    [ -e "$found" ] && exit 0
done
if [ "$(id -u)" = "0" ] && command -v apt-get >/dev/null 2>&1; then
    echo "installing libllvm19 (Mitsuba's llvm_ad_rgb variant needs LLVM >= 19)"
    apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq libllvm19 >/dev/null \
        || echo "warning: could not install libllvm19; synthglass will fall back to scalar_rgb"
elif command -v apt-get >/dev/null 2>&1; then
    echo "note: run 'sudo apt-get install libllvm19' for Mitsuba's fast llvm_ad_rgb variant"
else
    echo "note: install LLVM >= 19 and set DRJIT_LIBLLVM_PATH for Mitsuba's fast llvm_ad_rgb variant"
fi
exit 0
