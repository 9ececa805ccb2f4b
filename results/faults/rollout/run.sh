#!/bin/bash
# lerobot-rollout on the simulated UR5 (place), EmbodiSteer, with and without link faults; one stats JSON each.
cd "$(dirname "$0")/../../.." && mkdir -p "${OUT:-outputs/rollout_faults}"
for seed in 1 2 3; do
  .venv/bin/embodisteer export-scene --tasks=place --robots=ur5 --seed=$seed --out=${OUT:-outputs/rollout_faults}/cell_$seed.yaml > /dev/null 2>&1
  for f in "0 0" "0.2 0.2"; do
    set -- $f
    HF_HUB_OFFLINE=1 OMP_NUM_THREADS=1 timeout 300 .venv/bin/lerobot-rollout --strategy.type=base --policy.path=lerobot_embodisteer/assets/policies/place --fps=10 --duration=20 \
      --policy.steering.method=embodisteer --policy.steering.robot=ur5 --policy.steering.scene=${OUT:-outputs/rollout_faults}/cell_$seed.yaml \
      --robot.type=embodisteer_sim --robot.arm=ur5 --robot.task=place --robot.obstacles=${OUT:-outputs/rollout_faults}/cell_$seed.yaml --robot.seed=$seed \
      --robot.repeat_obs_p=$1 --robot.drop_action_p=$2 --robot.stats_path=${OUT:-outputs/rollout_faults}/stats_${seed}_$1.json \
      --return_to_initial_position=false --play_sounds=false > ${OUT:-outputs/rollout_faults}/log_${seed}_$1.txt 2>&1
    echo "seed $seed p=$1 rc=$?"
  done
done
