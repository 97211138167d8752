# hmcrad view in a real browser (Debian's chromium, headless, WebGL through SwiftShader): the page's
# picture from the scene camera against `hmcrad render` of the same result, camera and exposure; the
# controls change the picture; a pick shows the leaf's irradiance and standard error from the file.
# Run: bash tests/e2e/view.sh HMCRAD SOURCE_DIR
source "$(dirname "$0")/lib/common.bash"
CHROMIUM=$(command -v chromium || true)
if [[ -z $CHROMIUM ]]; then
  echo "FAIL: chromium missing: run scripts/install-deps.sh --test"
  exit 1
fi
PY=/usr/bin/python3
R=$WORK/s1.h5
check "a scene1 run" "$HMCRAD" run "$SRC/config/scene1.toml" --photons 200000 --out "$R" -q
check "hmcrad view writes the page" "$HMCRAD" view "$R" --out "$WORK/page" -q
for f in index.html viewer.js three.min.js scene.js; do check "page file $f" test -s "$WORK/page/$f"; done
check "the page fetches nothing from the network" bash -c "! grep -hoE '(src|href)=\"(https?:)?//' '$WORK/page/index.html'"
check "view keeps an existing page without --force (exit 2)" \
  bash -c "'$HMCRAD' view '$R' --out '$WORK/page' -q 2>/dev/null; [[ \$? -eq 2 ]]"

# The render with the page's own exposure (the scene.js scale, in stops) and tone curve.
stops=$($PY -c "import re,math,sys; print(math.log2(float(re.search(r'\"exposure_scale\":([0-9.eE+-]+)', open(sys.argv[1]).read()).group(1))))" "$WORK/page/scene.js")
check "render of the same camera at the page's exposure ($stops stops)" \
  "$HMCRAD" render "$R" -o "$WORK/render.exr" --exposure "$stops" --spp 4 -q

shot() {  # shot NAME QUERY: a 640 x 512 screenshot of the page with URL parameters QUERY
  "$CHROMIUM" --headless --no-sandbox --disable-gpu --use-gl=swiftshader --enable-unsafe-swiftshader \
    --hide-scrollbars --window-size=640,512 --virtual-time-budget=8000 --screenshot="$WORK/$1.png" \
    "file://$WORK/page/index.html?ui=0&$2" >/dev/null 2>&1
  test -s "$WORK/$1.png"
}
diff_png() {  # diff_png A B: mean absolute difference of 8-bit RGB values
  $PY - "$1" "$2" <<'EOF2'
import sys
import matplotlib.image as im
import numpy as np
a, b = (np.asarray(im.imread(p))[..., :3].astype(float) * 255 for p in sys.argv[1:])
assert a.shape == b.shape, (a.shape, b.shape)
print(f"{np.abs(a - b).mean():.3f}")
EOF2
}
check "screenshot from the scene camera" shot scene "mode=constant"
d=$(diff_png "$WORK/scene.png" "$WORK/render.png")
echo "  mean |page - render| = $d (8-bit levels)"
# Bound: both draw the same leaves with the same exposure, tone curve and sRGB encoding; they differ in
# the glass sphere (render refracts the room through it, the page shows a faint ball: about 2% of the
# image at up to ~100 levels), in anti-aliasing along edges (render: 4 stratified samples, the page:
# the rasteriser's), and by 1-level rounding. Measured about 2 here; a wrong camera, exposure or curve
# gives 15 or more.
check "the page matches the render: mean difference $d < 6" $PY -c "import sys; sys.exit(0 if $d < 6 else 1)"
dark=$(diff_png "$WORK/scene.png" "$WORK/scene.png")
check "(the comparison can fail: the picture against a copy of itself is $dark, against the render $d)" \
  $PY -c "import sys; sys.exit(0 if $dark == 0 and $d > 0 else 1)"

for control in "interpolated:mode=interpolated" "exposure:exposure=2" "orbit:orbit=40,10" "walk:walk=1,0.5,0" "edges:mode=edges"; do
  name=${control%%:*}
  check "screenshot after $name" shot "$name" "${control#*:}"
  d=$(diff_png "$WORK/scene.png" "$WORK/$name.png")
  check "$name changes the picture (mean difference $d > 0.5)" $PY -c "import sys; sys.exit(0 if $d > 0.5 else 1)"
done

# A pick at the bottom centre of the picture (the lit floor): the page's numbers are the file's.
"$CHROMIUM" --headless --no-sandbox --disable-gpu --use-gl=swiftshader --enable-unsafe-swiftshader \
  --window-size=640,512 --virtual-time-budget=8000 --dump-dom "file://$WORK/page/index.html?pick=320,500" \
  > "$WORK/pick.html" 2>/dev/null
check "the pick names a floor leaf and shows its irradiance and standard error" \
  env PYTHONPATH="$SRC/python" $PY - "$WORK/pick.html" "$R" <<'EOF2'
import html, re, sys
import hmcrad
text = html.unescape(open(sys.argv[1]).read())
m = re.search(r'<div id="pick" data-leaf="(\d+)">([^<]*)</div>', text)
assert m, "no pick in the page"
leaf, shown = int(m.group(1)), m.group(2)
print("  page:", shown.replace("\n", " | "))
r = hmcrad.Result(sys.argv[2])
assert shown.startswith("floor,"), shown
e = [float(v) for v in re.search(r"E = \(([^)]*)\)", shown).group(1).split(",")]
se = [float(v) for v in re.search(r"standard error \(([^)]*)\)", shown).group(1).split(",")]
assert max(abs(a - b) / b for a, b in zip(e, r.leaves.irradiance[leaf])) < 1e-3, (e, r.leaves.irradiance[leaf])
assert max(abs(a - b) / b for a, b in zip(se, r.leaves.irradiance_stderr[leaf])) < 1e-3
EOF2
finish
