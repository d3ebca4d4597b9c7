#!/usr/bin/env bash
# Makes the README's two pictures from the shipped demo: docs/img/report.jpg (the top of
# report.html) and docs/img/figure.jpg (the deviation figure). Needs Debian's chromium.
# JPEG keeps them small (< 200 kB each). Usage, from the repository root:
#   bash docs/readme_pictures.sh
set -euo pipefail
cd "$(dirname "$0")/.."
out=target/readme-pictures
rm -rf "$out"
cargo run --release --quiet -- replay --labels recordings/demo_labels.json --out "$out" > /dev/null
figure=$(ls "$out"/figure_*.png | head -n 1)
size=$(python3 -c "import struct,sys; d=open(sys.argv[1],'rb').read(24); print('%d,%d' % struct.unpack('>II', d[16:24]))" "$figure")
cat > "$out/figure.html" <<HTML
<!DOCTYPE html><html><body style="margin:0;background:#fff"><img src="$(basename "$figure")"></body></html>
HTML
shot() {
  chromium --headless --no-sandbox --disable-gpu --disable-background-networking --disable-component-update \
    --disable-sync --no-first-run --hide-scrollbars --user-data-dir="$(mktemp -d)" \
    --window-size="$2" --screenshot="$3" "file://$PWD/$1" 2> /dev/null
}
shot "$out/report.html" 1000,1250 docs/img/report.jpg
shot "$out/figure.html" "$size" docs/img/figure.jpg
ls -l docs/img/report.jpg docs/img/figure.jpg
