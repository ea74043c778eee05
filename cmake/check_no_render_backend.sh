#!/bin/sh
# Fails when the executable $1 needs a render backend's shared library (its ELF NEEDED entries:
# what the linker linked, not what happens to be loaded), naming each one found.
set -eu
[ -x "$1" ] || { echo "no executable '$1'"; exit 2; }
needed=$(objdump -p "$1" | awk '$1 == "NEEDED" { print $2 }')
[ -n "$needed" ] || { echo "objdump found no NEEDED entries in '$1'"; exit 2; }
bad=$(printf '%s\n' "$needed" | grep -E '^lib(embree|EGL|GLES|OpenGL|GL|assimp|turbojpeg|tbb)' || true)
if [ -n "$bad" ]; then
  echo "$1 links a render backend:"; printf '  %s\n' $bad; exit 1
fi
echo "$1 links no render backend ($(printf '%s\n' "$needed" | wc -l) libraries: $(echo $needed))"
