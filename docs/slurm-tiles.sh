#!/usr/bin/env bash
# The ground truth of one frame as a Slurm job array: N tiles (`rsm reference --tile K/N`),
# one array task each, then one job that merges them (`rsm merge`) once all succeeded.
#
#   docs/slurm-tiles.sh SCENE N WORK [rsm reference options...]
#
# (SCENE `-`: the built-in Cornell box)
# e.g. docs/slurm-tiles.sh scenes/cornell/scene.toml 32 /scratch/cornell \
#          --width 1920 --height 1080 --spp 32768
#
# writes WORK/tiles/K (tile K's reference.exr and tile.json), WORK/logs, and, when every
# tile is done, WORK/merged/reference.exr and its previews: byte for byte what one
# `rsm reference SCENE ...` on one machine writes. Every node needs the `rsm` binary ($RSM,
# default `rsm` on the PATH) and the scene's files at the same paths (a shared file
# system). Extra sbatch options (partition, time, cores per task) go in $SBATCH_OPTS; each
# task uses the cores Slurm gives it (--threads from SLURM_CPUS_PER_TASK when set).
# N may not exceed the frame's height (each tile needs a row: `rsm reference` refuses it,
# and the merge job would then never run); WORK/tiles must be empty (tiles of an earlier
# run would not merge). Prints the two job ids. docs/slurm-check.sh runs this on a local
# single-node Slurm.
set -euo pipefail

if [ "$#" -lt 3 ]; then
    sed -n '2,20p' "$0" | sed 's/^# \{0,1\}//'
    exit 2
fi
scene="$1"
count="$2"
work="$3"
shift 3
rsm="${RSM:-rsm}"
case "$count" in
    '' | *[!0-9]*) echo "N must be a whole number, not '$count'" >&2; exit 2 ;;
esac
if [ "$count" -lt 1 ]; then
    echo "N must be at least 1" >&2
    exit 2
fi
if [ -d "$work/tiles" ] && [ -n "$(ls -A "$work/tiles")" ]; then
    echo "$work/tiles is not empty: tiles of another run would not merge; remove it" >&2
    exit 2
fi
mkdir -p "$work/tiles" "$work/logs"
# The cores Slurm gives a task, unless the options name --threads themselves.
add_threads=1
for a in "$@"; do
    case "$a" in --threads | --threads=*) add_threads=0 ;; esac
done
# Quote the scene and the options once, for the job scripts.
scene_arg=""
if [ "$scene" != "-" ]; then scene_arg="$(printf '%q' "$scene")"; fi
options=""
for a in "$@"; do
    options="$options $(printf '%q' "$a")"
done

# shellcheck disable=SC2086
array=$(sbatch --parsable ${SBATCH_OPTS:-} \
    --job-name=rsm-tiles --array="0-$((count - 1))" \
    --output="$work/logs/tile-%a.out" --error="$work/logs/tile-%a.err" <<JOB
#!/usr/bin/env bash
set -euo pipefail
threads=()
if [ "$add_threads" = 1 ] && [ -n "\${SLURM_CPUS_PER_TASK:-}" ]; then
    threads=(--threads "\$SLURM_CPUS_PER_TASK")
fi
exec $(printf '%q' "$rsm") reference $scene_arg $options \
    --tile "\$SLURM_ARRAY_TASK_ID/$count" --out $(printf '%q' "$work")/tiles/"\$SLURM_ARRAY_TASK_ID" \
    "\${threads[@]}"
JOB
)
array="${array%%;*}"

# shellcheck disable=SC2086
merge=$(sbatch --parsable ${SBATCH_OPTS:-} \
    --job-name=rsm-merge --dependency="afterok:$array" \
    --output="$work/logs/merge.out" --error="$work/logs/merge.err" <<JOB
#!/usr/bin/env bash
set -euo pipefail
exec $(printf '%q' "$rsm") merge $(printf '%q' "$work")/tiles/* --out $(printf '%q' "$work")/merged
JOB
)
merge="${merge%%;*}"
echo "tiles: job $array (array 0-$((count - 1))); merge: job $merge"
