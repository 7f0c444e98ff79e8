#!/usr/bin/env bash
# Render an ndrisk report.html in a real headless browser (Debian chromium), save a screenshot, and fail when the
# page logs console errors or the screenshot is missing. Installs nothing.
#
#   scripts/report-screenshot.sh [REPORT_HTML] [SCREENSHOT_PNG]
#     REPORT_HTML     default: reports/reference/report.html
#     SCREENSHOT_PNG  default: next to the report, screenshot.png
#   env: CHROMIUM (default /usr/bin/chromium), WINDOW (default 1280,4000), SECTION (a section id such as
#        `drivers`: the page is rendered with that section alone under its own head and styles, so the screenshot
#        shows it; an id the report lacks is an error)
#
# Exit codes: 0 rendered without console errors; 1 console errors / no screenshot; 2 usage or chromium missing.
set -euo pipefail
cd "$(dirname "$0")/.."

report="${1:-reports/reference/report.html}"
shot="${2:-$(dirname "$report")/screenshot.png}"
chromium="${CHROMIUM:-/usr/bin/chromium}"
window="${WINDOW:-1280,4000}"
section="${SECTION:-}"
one=""

if [[ ! -x "$chromium" ]]; then
  echo "error: $chromium not found. Install Debian's chromium first, e.g.:" >&2
  echo "  sudo apt-get update && sudo apt-get install -y chromium" >&2
  exit 2
fi
if [[ ! -f "$report" ]]; then
  echo "error: $report does not exist (make one with: cargo run -- run --out reports/run)" >&2
  exit 2
fi

abs_report="$(cd "$(dirname "$report")" && pwd)/$(basename "$report")"
if [[ -n "$section" ]]; then
  # The page's head (styles) and the one section, beside the report so relative links still resolve.
  one="$(dirname "$abs_report")/.screenshot-$section.html"
  python3 - "$abs_report" "$section" "$one" <<'PY' || exit 1
import re, sys
page = open(sys.argv[1], encoding="utf-8").read()
m = re.search(r'<section id="%s">.*?</section>' % re.escape(sys.argv[2]), page, re.S)
if not m:
    sys.exit(f"error: {sys.argv[1]} has no section id={sys.argv[2]!r}")
head = page.split("<body>", 1)[0]
open(sys.argv[3], "w", encoding="utf-8").write(head + "<body>\n<main>\n" + m.group(0) + "\n</main>\n</body>\n</html>\n")
PY
  abs_report="$one"
fi
mkdir -p "$(dirname "$shot")"
abs_shot="$(cd "$(dirname "$shot")" && pwd)/$(basename "$shot")"
profile="$(mktemp -d)"
log="$(mktemp)"
trap 'rm -rf "$profile" "$log" ${one:+"$one"}' EXIT
rm -f "$abs_shot"

# No network: the report must be self-contained. --enable-logging=stderr --v=0 makes chromium print the page's
# console messages (CONSOLE lines) and load failures on stderr.
"$chromium" --headless --no-sandbox --disable-gpu --disable-quic --no-first-run --disable-background-networking \
  --disable-component-update --disable-sync --disable-extensions --disable-dev-shm-usage \
  --user-data-dir="$profile" --enable-logging=stderr --v=0 --hide-scrollbars \
  --window-size="$window" --screenshot="$abs_shot" "file://$abs_report" >"$log" 2>&1 || {
  echo "error: chromium exited with status $?; its log:" >&2
  cat "$log" >&2
  exit 1
}

# Console errors, uncaught exceptions, and resources that failed to load (an external request in an offline page).
if grep -E "Uncaught|ERROR:CONSOLE|CONSOLE\(.*\)\] \"?(Error|Uncaught)|Failed to load resource|net::ERR_" "$log" >&2; then
  echo "error: the page logged console errors (above) while rendering $report" >&2
  exit 1
fi
if [[ ! -s "$abs_shot" ]]; then
  echo "error: no screenshot was written to $shot; chromium log:" >&2
  cat "$log" >&2
  exit 1
fi
echo "ok: $report rendered without console errors; screenshot $shot ($(wc -c <"$abs_shot") bytes)"
