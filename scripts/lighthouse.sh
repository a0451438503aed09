#!/usr/bin/env bash
# Lighthouse 12.2.3 (performance, accessibility, best-practices; its default
# mobile profile with simulated throttling) against the built app, served on
# 127.0.0.1 by the end-to-end tests' server. Writes the section
# "## Lighthouse" of BENCHMARKS.md (other sections kept).
#
#   RUNS=5 scripts/lighthouse.sh [DIST]   # default: the dist scripts/e2e.sh built
#
# Lighthouse's scores vary from run to run (its simulation starts from a
# real, unthrottled load, and this machine's two cores are shared with the
# browser's own processes), so it runs RUNS times and reports every run and
# their median, the figure Lighthouse's own guidance on variability uses.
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
RUNS=${RUNS:-5}
rm -f "$LH"/report-*.json
for i in $(seq 1 "$RUNS"); do
  CHROME_PATH=/usr/bin/chromium "$LH/node_modules/.bin/lighthouse" "http://127.0.0.1:$PORT/" --quiet \
    --chrome-flags="--headless=new --no-sandbox --no-first-run --disable-background-networking --disable-component-update --disable-sync --disable-quic" \
    --only-categories=performance,accessibility,best-practices --output=json --output-path="$LH/report-$i.json"
done
export REPORTS="$LH" RUNS COMMIT=$(git rev-parse --short HEAD)
python3 - <<'PY'
import datetime, json, os, statistics
from pathlib import Path
runs = [json.load(open(f"{os.environ['REPORTS']}/report-{i}.json")) for i in range(1, int(os.environ["RUNS"]) + 1)]
keys = ["performance", "accessibility", "best-practices"]
score = lambda r, key: r["categories"][key]["score"]
# The run whose performance score is the median (the upper one of an even count, as
# in the table) stands for the others in the detail below.
r = sorted(runs, key=lambda r: score(r, "performance"))[len(runs) // 2]
cats, a = r["categories"], r["audits"]
s = r["configSettings"]
lines = ["## Lighthouse", "",
    f"Lighthouse {r['lighthouseVersion']} against the built app (`scripts/lighthouse.sh`, release build of commit {os.environ['COMMIT']}, "
    f"{datetime.date.today()}), served on 127.0.0.1; {s['formFactor']} profile, {s['throttlingMethod']} throttling "
    f"(Lighthouse's slow-4G and 4× CPU model), headless Chromium; {len(runs)} runs, one after another.", "",
    "| category | median | every run | bar (issue 5) |", "|---|---:|---|---:|"]
bars = {"performance": 0.9, "accessibility": 0.95, "best-practices": 0.95}
for key in keys:
    each = [score(x, key) for x in runs]
    lines.append(f"| {cats[key]['title']} | {statistics.median_high(each):.2f} | {', '.join(f'{v:.2f}' for v in each)} | {bars[key]} |")
metric = lambda x, k: x["audits"][k]["numericValue"]
lines += ["", "Total blocking time in each run: " + ", ".join(f"{metric(x, 'total-blocking-time'):.0f} ms" for x in runs)
    + "; largest contentful paint: " + ", ".join(f"{metric(x, 'largest-contentful-paint') / 1000:.1f} s" for x in runs) + ".", "",
    "Performance detail of the median run: " + "; ".join(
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
lines += ["", "The test server gzips text and wasm, as a static host does. The page's module has no network in it "
    "and is fetched after the first paint; the analysis worker fetches and compiles its own module off the main thread, "
    "and the first view is static HTML that the app replaces in place.", ""]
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
