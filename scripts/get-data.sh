#!/usr/bin/env bash
# The motion data the README's commands read: the Bandai-Namco Research Motion dataset (CC BY-NC 4.0), the files of
# data/subsets/*.txt, laid out as data/bandai-namco/dataset-{1,2}/ (each clip's .bvh and .json, and cfg/).
#   LOCAL   a copy with that layout already (default ../shared/data/bandai-namco): linked, nothing downloaded
# Without one it clones the upstream repository at the pinned commit, fetching only those files (git, network).
set -euo pipefail
cd "$(dirname "$0")/.."
UPSTREAM=https://github.com/BandaiNamcoResearchInc/Bandai-Namco-Research-Motiondataset.git
COMMIT=74ead3ba1ae4696404e6086233779f60de8bf9ef
DEST=data/bandai-namco
LOCAL=${LOCAL:-../shared/data/bandai-namco}
lists=(data/subsets/locomotion.txt data/subsets/acyclic.txt)

if [ -e "$DEST/dataset-2" ]; then
  echo "$DEST is there"
elif [ -d "$LOCAL/dataset-2" ]; then
  ln -sfn "$(cd "$LOCAL" && pwd)" "$DEST"
  echo "$DEST -> $LOCAL (a local copy)"
else
  tmp=$(mktemp -d)
  trap 'rm -rf "$tmp"' EXIT
  echo "fetching the subsets' files from $UPSTREAM at $COMMIT"
  git clone --quiet --filter=blob:none --no-checkout "$UPSTREAM" "$tmp/upstream"
  # dataset-N/NAME.bvh here is dataset/Bandai-Namco-Research-Motiondataset-N/data/NAME.bvh upstream.
  upstream_path() { sed -E 's#^dataset-([0-9])/#dataset/Bandai-Namco-Research-Motiondataset-\1/data/#' ; }
  {
    cat "${lists[@]}" | upstream_path
    cat "${lists[@]}" | sed 's/\.bvh$/.json/' | upstream_path
    printf 'dataset/Bandai-Namco-Research-Motiondataset-%s/cfg/\n' 1 2
  } > "$tmp/paths"
  git -C "$tmp/upstream" sparse-checkout set --no-cone --stdin < "$tmp/paths"
  git -C "$tmp/upstream" checkout --quiet "$COMMIT"
  mkdir -p "$DEST"
  for n in 1 2; do
    src="$tmp/upstream/dataset/Bandai-Namco-Research-Motiondataset-$n"
    mkdir -p "$DEST/dataset-$n"
    cp -r "$src/cfg" "$DEST/dataset-$n/"
    find "$src/data" -maxdepth 1 -type f -exec cp {} "$DEST/dataset-$n/" \;
  done
  echo "wrote $DEST"
fi
# Every listed clip must be there (a partial download or a wrong copy is an error, not a smaller dataset).
missing=$(cat "${lists[@]}" | while read -r f; do [ -f "$DEST/$f" ] || echo "$f"; done | wc -l)
[ "$missing" -eq 0 ] || { echo "$missing listed clips are missing from $DEST" >&2; exit 1; }
echo "$(cat "${lists[@]}" | wc -l) clips in $DEST ($(cat data/subsets/locomotion.txt | wc -l) locomotion, $(cat data/subsets/acyclic.txt | wc -l) acyclic)"
