#!/bin/sh
# egoexo-slam skips a frame that does not decode, says which, and goes on (issue 4, bad input).
# $1: egoexo-slam, $2: the KITTI clip folder, $3: a scratch folder.
set -e
mkdir -p "$3"
printf 'not a png' > "$3/broken.png"
{
  echo "# timestamp path"
  for i in 0 1 2 3 4 5; do echo "0.$i $2/image_0/00000$i.png"; done
  echo "0.65 $3/broken.png"
  for i in 7 8 9; do echo "0.$i $2/image_0/00000$i.png"; done
} > "$3/list.txt"
out=$("$1" --images "$3/list.txt" --calib "$2/calib.yaml" --out "$3/traj.txt" --quiet 2>&1) || true
echo "$out"
echo "$out" | grep -q "skipping: .*broken.png" || { echo "FAIL: no message naming broken.png"; exit 1; }
echo "$out" | grep -q "frames 9 (1 unreadable skipped)" || { echo "FAIL: frames after it not processed"; exit 1; }
