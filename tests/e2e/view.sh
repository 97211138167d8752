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
page_stops() {  # the page's exposure (its scene.js scale) in stops
  $PY -c "import re,math,sys; print(math.log2(float(re.search(r'\"exposure_scale\":([0-9.eE+-]+)', open(sys.argv[1]).read()).group(1))))" "$1/scene.js"
}
stops=$(page_stops "$WORK/page")
check "render of the same camera at the page's exposure ($stops stops)" \
  "$HMCRAD" render "$R" -o "$WORK/render.exr" --exposure "$stops" --spp 4 -q

shot() {  # shot NAME QUERY [PAGE]: a 640 x 512 screenshot of the page (default page/) with URL parameters QUERY
  "$CHROMIUM" --headless --no-sandbox --disable-gpu --use-gl=swiftshader --enable-unsafe-swiftshader \
    --hide-scrollbars --window-size=640,512 --virtual-time-budget=8000 --screenshot="$WORK/$1.png" \
    "file://$WORK/${3:-page}/index.html?ui=0&$2" >/dev/null 2>&1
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
check "the same without the glass sphere" shot nosphere "mode=constant&spheres=0"
# The glass sphere is the view-dependent part: render refracts the room through it, the page draws a
# faint ball. Its pixels (where the page with and without it differ, widened by 2 pixels for edge
# anti-aliasing) are left out of the comparison; everywhere else both show the same leaves with the
# same exposure, tone curve and sRGB encoding and differ by anti-aliasing along leaf and object edges
# (render: 4 stratified samples per pixel; the page: the rasteriser's) and 1-level rounding: measured
# 0.1 to 0.3 levels here, where a wrong camera, exposure or tone curve gives 10 or more. Bound: 1.5.
compare=$($PY - "$WORK/scene.png" "$WORK/render.png" "$WORK/nosphere.png" <<'EOF2'
import sys
import matplotlib.image as im
import numpy as np
page, render, nosphere = (np.asarray(im.imread(p))[..., :3].astype(float) * 255 for p in sys.argv[1:])
assert page.shape == render.shape == (512, 640, 3), (page.shape, render.shape)
glass = np.abs(page - nosphere).max(axis=2) > 0
for _ in range(2):  # widen by one pixel each way
    g = glass.copy()
    g[1:] |= glass[:-1]; g[:-1] |= glass[1:]; g[:, 1:] |= glass[:, :-1]; g[:, :-1] |= glass[:, 1:]
    glass = g
d = np.abs(page - render).mean(axis=2)
print(f"{d[~glass].mean():.3f} {d.mean():.3f} {glass.mean():.3f}")
EOF2
)
read -r outside whole glass <<<"$compare"
echo "  mean |page - render| = $outside levels outside the glass sphere ($glass of the image), $whole over the whole image"
check "the page matches the render outside the glass sphere: $outside < 1.5" $PY -c "import sys; sys.exit(0 if $outside < 1.5 else 1)"
check "the sphere is a small part of the picture ($glass < 0.25)" $PY -c "import sys; sys.exit(0 if 0 < $glass < 0.25 else 1)"
dark=$(diff_png "$WORK/scene.png" "$WORK/scene.png")
check "(the comparison can fail: the picture against a copy of itself is $dark, against the render $whole)" \
  $PY -c "import sys; sys.exit(0 if $dark == 0 and $whole > 0 else 1)"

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

# Triangle patches (scene2 as triangles; no glass, so the whole picture is compared): the page draws
# triangle leaves as the render does. Same bound and reasons as above (measured 0.07 here).
T=$WORK/tri.h5
check "a scene2-triangles run" "$HMCRAD" run "$SRC/config/scene2-triangles.toml" --photons 100000 --out "$T" -q
check "hmcrad view writes the page of triangle leaves" "$HMCRAD" view "$T" --out "$WORK/tri-page" -q
check "render of triangle leaves at the page's exposure" \
  "$HMCRAD" render "$T" -o "$WORK/tri-render.exr" --exposure "$(page_stops "$WORK/tri-page")" --spp 4 -q
check "screenshot of triangle leaves from the scene camera" shot tri "mode=constant" tri-page
tri=$(diff_png "$WORK/tri.png" "$WORK/tri-render.png")
level=$($PY -c "import sys, matplotlib.image as im; print(f'{im.imread(sys.argv[1])[..., :3].mean() * 255:.1f}')" "$WORK/tri.png")
check "(the triangle comparison can fail: the page is not blank, mean level $level > 20)" \
  $PY -c "import sys; sys.exit(0 if $level > 20 else 1)"
check "the triangle page matches its render: $tri < 1.5" $PY -c "import sys; sys.exit(0 if $tri < 1.5 else 1)"
check "screenshot of triangle leaves interpolated" shot tri-interpolated "mode=interpolated" tri-page
d=$(diff_png "$WORK/tri.png" "$WORK/tri-interpolated.png")
check "interpolation changes the triangle picture (mean difference $d > 0.5)" $PY -c "import sys; sys.exit(0 if $d > 0.5 else 1)"
finish
