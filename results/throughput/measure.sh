#!/usr/bin/env bash
# Episodes per minute of one code tree on the results/ray/throughput.md slice (place, 4 arms x ee, embodisteer,
# protocol obstacles, 4 seeds, one lockstep batch of 4: 4 units, 32 episodes), for one configuration.
#   results/throughput/measure.sh TREE OUT CONFIG     CONFIG: j1 (local --jobs=1, pinned to one core with taskset)
#                                                             j2 (local --jobs=2) | ray (Ray, 2 workers)
# TREE: a checkout (its lerobot_embodisteer is put first on PYTHONPATH; the venv is /work/main/.venv).
# Prints one line: config, process wall (s), user+sys CPU (s) of the process tree that time sees, meta.wall_s.
set -euo pipefail
TREE=$(realpath "$1"); OUT=$(realpath -m "$2"); CONFIG=$3
A="--tasks=place --robots=ur5,panda,xarm6,gen3_6dof --methods=ee,embodisteer --obstacles=protocol --episodes=4
   --eval_batch=4 --checkpoints=place=lerobot_embodisteer/assets/policies/place --embed_task=none --floating=false"
case $CONFIG in
  j1) PRE="taskset -c 0"; EXTRA="--jobs=1" ;;
  j2) PRE=""; EXTRA="--jobs=2" ;;
  ray) PRE=""; EXTRA="--backend=ray --ray.workers=2" ;;
  *) echo "unknown config $CONFIG" >&2; exit 2 ;;
esac
rm -rf "$OUT"
cd "$TREE"
export HF_HUB_OFFLINE=1 PYTHONPATH="$TREE"
# shellcheck disable=SC2086
/usr/bin/time -f "%e %U %S" -o "$OUT.time" $PRE /work/main/.venv/bin/embodisteer reproduce --out="$OUT" $A $EXTRA \
  > "$OUT.log" 2>&1
read -r wall user sys < "$OUT.time"
meta=$(/work/main/.venv/bin/python -c "import json,sys; print(json.load(open(sys.argv[1]))['meta']['wall_s'])" \
  "$OUT/results.json")
echo "$CONFIG wall_s=$wall cpu_s=$(echo "$user + $sys" | bc) meta_wall_s=$meta"
