# hmcrad export -o OUT.glb: a glTF 2.0 binary that the Khronos validator (npm gltf-validator) passes,
# whose vertex colours are the PLY export's display colours and whose _RADIOSITY is its radiosity.
# Run: bash tests/e2e/gltf.sh HMCRAD SOURCE_DIR
source "$(dirname "$0")/lib/common.bash"
VALIDATOR=$SRC/viewer/node_modules/gltf-validator
if [[ ! -d $VALIDATOR ]]; then
  echo "FAIL: $VALIDATOR missing: run scripts/install-deps.sh --test (npm ci in viewer/)"
  exit 1
fi
R=$WORK/s1.h5
check "a small scene1 run" "$HMCRAD" run "$SRC/config/scene1.toml" --photons 50000 --out "$R" -q
for mode in "" "--interpolate"; do
  name=$WORK/s1${mode:+-interpolated}
  check "export -o .glb $mode" "$HMCRAD" export "$R" -o "$name.glb" $mode -q
  check "export -o .ply $mode (the same mesh as PLY)" "$HMCRAD" export "$R" -o "$name.ply" --ascii $mode -q
  check "the Khronos validator finds no error or warning in $name.glb" node - "$VALIDATOR" "$name.glb" <<'EOF2'
const [validatorDir, file] = process.argv.slice(2);
const validator = require(validatorDir);
const data = new Uint8Array(require('fs').readFileSync(file));
validator.validateBytes(data).then((report) => {
  const i = report.issues;
  console.log(`  ${file}: ${i.numErrors} errors, ${i.numWarnings} warnings, ${i.numInfos} infos, ${i.numHints} hints`);
  for (const m of i.messages.filter((m) => m.severity <= 1)) console.log('   ', m.code, m.message, m.pointer || '');
  process.exit(i.numErrors === 0 && i.numWarnings === 0 ? 0 : 1);
}, (e) => { console.log(e); process.exit(1); });
EOF2
  check "COLOR_0 is PLY's colour before the sRGB encoding, _RADIOSITY its radiosity" /usr/bin/python3 - "$name.glb" "$name.ply" <<'EOF2'
import json, struct, sys
import numpy as np
glb, ply = sys.argv[1:]
b = open(glb, "rb").read()
magic, version, length = struct.unpack_from("<III", b, 0)
assert magic == 0x46546C67 and version == 2 and length == len(b), (magic, version, length, len(b))
jlen, jtype = struct.unpack_from("<II", b, 12)
doc = json.loads(b[20:20 + jlen])
blen, btype = struct.unpack_from("<II", b, 20 + jlen)
binary = b[28 + jlen:28 + jlen + blen]
def accessor(i):
    a = doc["accessors"][i]; v = doc["bufferViews"][a["bufferView"]]
    dt = {5126: "<f4", 5125: "<u4"}[a["componentType"]]
    n = {"VEC3": 3, "SCALAR": 1}[a["type"]]
    return np.frombuffer(binary, dt, a["count"] * n, v["byteOffset"]).reshape(a["count"], n)
prim = doc["meshes"][0]["primitives"][0]
pos, col, rad = (accessor(prim["attributes"][k]) for k in ("POSITION", "COLOR_0", "_RADIOSITY"))
idx = accessor(prim["indices"]).reshape(-1, 3)
lines = open(ply).read().split("\n")
nv = int(next(l for l in lines if l.startswith("element vertex")).split()[2])
body = lines[lines.index("end_header") + 1:]
vert = np.array([list(map(float, l.split())) for l in body[:nv]])
faces = np.array([list(map(int, l.split()))[1:] for l in body[nv:] if l.strip()])
assert np.allclose(pos, vert[:, 0:3], atol=1e-5) and (idx == faces).all()
assert np.allclose(rad, vert[:, 3:6], rtol=1e-5, atol=1e-6)
srgb = np.where(col <= 0.0031308, 12.92 * col, 1.055 * np.power(col, 1 / 2.4) - 0.055)
assert np.abs(np.rint(255 * srgb) - vert[:, 6:9]).max() <= 1, "colours differ"
assert doc["materials"][0]["extensions"]["KHR_materials_unlit"] == {}
print(f"  {glb}: {len(pos)} vertices, {len(idx)} triangles match the PLY export")
EOF2
done
# The validator's verdict can fail: a GLB with a broken length must be reported.
head -c 2000 "$WORK/s1.glb" > "$WORK/broken.glb"
check "(the validator rejects a truncated file)" bash -c "! node -e \"
const v = require('$VALIDATOR'); v.validateBytes(new Uint8Array(require('fs').readFileSync('$WORK/broken.glb')))
  .then((r) => process.exit(r.issues.numErrors > 0 ? 1 : 0), () => process.exit(1));\""
check "export refuses an unknown extension (exit 2)" bash -c "'$HMCRAD' export '$R' -o '$WORK/x.obj' -q 2>/dev/null; [[ \$? -eq 2 ]]"
finish
