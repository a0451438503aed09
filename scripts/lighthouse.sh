#!/usr/bin/env bash
# Lighthouse 12.2.3 (performance, accessibility, best-practices; its default
# mobile profile with simulated throttling) against the built app, served on
# 127.0.0.1 by the end-to-end tests' server. Writes the section
# "## Lighthouse" of BENCHMARKS.md (other sections kept).
#
#   scripts/lighthouse.sh [DIST]   # default: the dist scripts/e2e.sh built
#
# Lighthouse is installed on first use into target/lighthouse (npm registry),
# not into the project's node_modules.
set -euo pipefail
cd "$(dirname "$0")/.."
TARGET=${CARGO_TARGET_DIR:-target}
DIST=${1:-$TARGET/e2e/dist}
[ -f "$DIST/index.html" ] || { echo "no build in $DIST: run scripts/e2e.sh first" >&2; exit 1; }
LH=target/lighthouse
[ -x "$LH/node_modules/.bin/lighthouse" ] || npm i --prefix "$LH" -E lighthouse@12.2.3 --no-audit --no-fund >&2
PORT=${PORT:-8765}
node --input-type=module -e "import { startServer } from './tests/e2e/server.mjs'; await startServer(process.argv[1], ${PORT});" "$DIST" &
server=$!
trap 'kill $server 2>/dev/null' EXIT
sleep 1
CHROME_PATH=/usr/bin/chromium "$LH/node_modules/.bin/lighthouse" "http://127.0.0.1:$PORT/" --quiet \
  --chrome-flags="--headless=new --no-sandbox --no-first-run --disable-background-networking --disable-component-update --disable-sync --disable-quic" \
  --only-categories=performance,accessibility,best-practices --output=json --output-path="$LH/report.json"
export REPORT_JSON="$LH/report.json" COMMIT=$(git rev-parse --short HEAD)
python3 - <<'PY'
import datetime, json, os
from pathlib import Path
r = json.load(open(os.environ["REPORT_JSON"]))
cats, a = r["categories"], r["audits"]
s = r["configSettings"]
lines = ["## Lighthouse", "",
    f"Lighthouse {r['lighthouseVersion']} against the built app (`scripts/lighthouse.sh`, release build of commit {os.environ['COMMIT']}, "
    f"{datetime.date.today()}), served on 127.0.0.1; {s['formFactor']} profile, {s['throttlingMethod']} throttling "
    "(Lighthouse's slow-4G and 4× CPU model), headless Chromium.", "",
    "| category | score | bar (issue 5) |", "|---|---:|---:|"]
bars = {"performance": 0.9, "accessibility": 0.95, "best-practices": 0.95}
for key in ["performance", "accessibility", "best-practices"]:
    lines.append(f"| {cats[key]['title']} | {cats[key]['score']:.2f} | {bars[key]} |")
lines += ["", "Performance detail: " + "; ".join(
    f"{a[k]['title']} {a[k]['displayValue']}" for k in
    ["first-contentful-paint", "largest-contentful-paint", "total-blocking-time", "speed-index", "cumulative-layout-shift"]) + ".", ""]
# What the page itself loads, and the worker's module, as Lighthouse saw them.
wasm = {}
for item in a["network-requests"]["details"]["items"]:
    name = item["url"].rsplit("/", 1)[-1]
    if name.endswith("_bg.wasm") and item.get("transferSize"):
        wasm.setdefault(name, (item["resourceSize"], item["transferSize"]))
for name, (size, sent) in sorted(wasm.items()):
    lines.append(f"- `{name}`: {size / 1e6:.2f} MB, {sent / 1e6:.2f} MB over the wire")
lines += ["", "The test server gzips text and wasm, as a static host does. The page's module has no network in it; "
    "the analysis worker fetches and compiles its own module off the main thread, and the first view is static HTML "
    "that the app replaces in place.", ""]
section = "\n".join(lines)
print(section)
path = Path("BENCHMARKS.md")
text = path.read_text()
start = text.find("## Lighthouse")
if start < 0:
    text = text.rstrip("\n") + "\n\n" + section
else:
    nxt = text.find("\n## ", start + 5)
    text = text[:start] + section + ("" if nxt < 0 else text[nxt:])
path.write_text(text)
PY
