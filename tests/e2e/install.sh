# cmake --install into a temporary prefix: the program (with --version and its man page), the Python
# package (and pip install ./python), and a tiny program built against the installed hmcrad::core; then
# the Debian package.
# Run: bash tests/e2e/install.sh HMCRAD SOURCE_DIR (the build folder is the program's folder).
source "$(dirname "$0")/lib/common.bash"
BUILD=$(dirname "$HMCRAD")
PREFIX=$WORK/prefix

check "cmake --install into a temporary prefix" cmake --install "$BUILD" --prefix "$PREFIX"
check "the installed program runs" test -x "$PREFIX/bin/hmcrad"
version=$("$PREFIX/bin/hmcrad" --version)
revision=$(git -C "$SRC" describe --always --tags 2>/dev/null || echo unknown)  # the build may add -dirty
check "--version names the source revision ($version)" grep -qF "source revision $revision" <<<"$version"
check "the installed program reads a mesh through its installed importer module" \
  "$PREFIX/bin/hmcrad" run "$SRC/config/open-floor-mesh.toml" --photons 1000 --out "$WORK/mesh.h5" -q
check "(the module is the installed one: none next to the program)" test ! -e "$PREFIX/bin/hmcrad_assimp.so" -a ! -e "$PREFIX/hmcrad_assimp.so"
check "the man page is installed" test -s "$PREFIX/share/man/man1/hmcrad.1"
check "the man page documents the commands" grep -q "export" "$PREFIX/share/man/man1/hmcrad.1"
check "the licence and the citation are installed" test -s "$PREFIX/share/doc/hmcrad/LICENSE" -a -s "$PREFIX/share/doc/hmcrad/CITATION.cff"
check "the installed Python package imports from the prefix alone" \
  env -C "$WORK" PYTHONPATH="$PREFIX/lib/python3/dist-packages" /usr/bin/python3 -c \
  "import hmcrad, sys; assert hmcrad.__file__.startswith('$PREFIX'), hmcrad.__file__; print(hmcrad.Result)"

# pip install ./python (the README's other way), into a virtual environment that sees Debian's numpy
# and h5py, offline (setuptools from Debian). From a copy, so the build leaves nothing in the checkout.
cp -r "$SRC/python" "$WORK/python-src"
check "a virtual environment with Debian's packages" /usr/bin/python3 -m venv --system-site-packages "$WORK/venv"
check "pip install ./python into it" env -C "$WORK" "$WORK/venv/bin/pip" install -q --no-build-isolation --no-deps \
  --no-index ./python-src
rm -rf "$WORK/python-src"
check "the pip-installed package imports from the environment" env -C "$WORK" "$WORK/venv/bin/python" -c \
  "import hmcrad; assert hmcrad.__file__.startswith('$WORK/venv/'), hmcrad.__file__; print(hmcrad.Result)"

# find_package(hmcrad) from the prefix; the comparison below must be able to fail, so it is checked
# against a wrong expectation too.
check "a program configures against the installed package" \
  cmake -S "$SRC/tests/install" -B "$WORK/consumer" -G Ninja -DCMAKE_PREFIX_PATH="$PREFIX" -DCMAKE_BUILD_TYPE=Release
check "and builds against hmcrad::core" cmake --build "$WORK/consumer"
out=$("$WORK/consumer/consumer" "$SRC/config/scene1.toml" || true)
echo "  consumer: $out"
expected="11 patches, 1 lights, 137.000 m^2"  # room 2 x 25 + 4 x 20, the box: top 1 + 4 sides x 1.5
check "the consumer reads scene1 through the library" grep -qF "$expected" <<<"$out"
check "(the consumer check can fail)" bash -c "! grep -qF '12 patches' <<<'$out'"

# The Debian package (CPack) holds the program, the man page and the Python package.
if command -v dpkg-deb >/dev/null; then
  check "cpack makes a .deb" bash -c "cd '$BUILD' && cpack -G DEB -B '$WORK/deb' >/dev/null"
  deb=$(ls "$WORK"/deb/hmcrad_*.deb 2>/dev/null | head -1)
  check "the .deb exists ($deb)" test -s "$deb"
  contents=$(dpkg-deb -c "$deb" 2>/dev/null || true)
  for f in ./usr/bin/hmcrad ./usr/share/man/man1/hmcrad.1 ./usr/lib/python3/dist-packages/hmcrad/result.py ./usr/include/hmcrad/scene.hpp; do
    check "the .deb holds $f" grep -qF " $f" <<<"$contents"
  done
  check "the .deb holds the mesh importer module" grep -qE " ./usr/lib/.*hmcrad/hmcrad_assimp.so" <<<"$contents"
fi
finish
