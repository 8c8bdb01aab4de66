#!/usr/bin/env bash
# One command per scenario for every table and figure kind of the thesis' §4.2
# (docs/REPRODUCTION.md): data generation → training of the chosen nets → eval reports →
# net-size sweeps (Tables 4.4–4.8) → optimiser and data-amount studies (Figs. 4.4, 4.9,
# scenario none) → robustness study (§4.2.2, scenario wall) → the chosen nets trained with
# three seeds → the hybrid planners against their cold experts.
#
# Three disjoint problem sets per scenario and expert: training (seed 1), tuning (seed
# 1001: every choice — clearance, epochs, the architecture to ship — is made on its
# reports and sweeps) and test (seed 3001: only reported, in the `eval`, `seeds` and
# `hybrid` steps; nothing is chosen on it).
#
#   scripts/reproduce.sh none|wall|trees [--size shipped|thesis|quick] [--out DIR] [--only STEPS]
#
#   --size shipped  the data sizes of the shipped nets (2 000–3 000 training trajectories,
#                   1 500 test problems) — the default; the data sets exist after one run
#          thesis   the thesis' sizes (18 000 none, 58 000 wall, 140 layouts × 1 000 trees)
#          quick    a smoke test: tens of trajectories, 2 epochs, one sweep cell (minutes)
#   --out DIR       reports, sweeps and nets (default repro/<scenario>-<size>)
#   --only STEPS    comma-separated subset of: data,train,eval,sweep,studies,robust,seeds,hybrid
#
# Every step is resumable: `generate` continues a data set shard by shard, `sweep` skips
# finished cells, and a trained net or a finished report is not redone. Re-running the
# command after a kill picks up where it stopped. Environment: CRANEPLAN (the binary;
# default: target/release/craneplan, built if missing), DATA (data root, default data),
# SPLIT (`train --split` of every training: default rows for --size shipped and quick, the
# split the shipped-size nets and their figures in docs/ were made with; auto for --size
# thesis: whole trajectories / tree layouts held out).
set -euo pipefail
cd "$(dirname "$0")/.."

scenario=${1:-}
case "$scenario" in none | wall | trees) shift ;; *)
    sed -n '2,/^set -euo/p' "$0" | sed '$d; s/^# \{0,1\}//'
    exit 2
    ;;
esac
size=shipped
out=
only=data,train,eval,sweep,studies,robust,seeds,hybrid
while [ $# -gt 0 ]; do
    case "$1" in
    --size) size=$2; shift 2 ;;
    --out) out=$2; shift 2 ;;
    --only) only=$2; shift 2 ;;
    *) echo "reproduce.sh: unknown argument '$1'" >&2; exit 2 ;;
    esac
done
case "$size" in shipped | thesis | quick) ;; *) echo "reproduce.sh: --size must be shipped, thesis or quick" >&2; exit 2 ;; esac
out=${out:-repro/$scenario-$size}
data=${DATA:-data}
want() { [[ ",$only," == *",$1,"* ]]; }

bin=${CRANEPLAN:-target/release/craneplan}
if [ ! -x "$bin" ]; then
    echo "reproduce.sh: building $bin (cargo build --release)"
    cargo build --release -p craneplan-app
fi
run() {
    echo "+ craneplan $*"
    "$bin" "$@"
}
split=(--split "${SPLIT:-$([ "$size" = thesis ] && echo auto || echo rows)}")

# Sizes: training trajectories per expert, test problems, goals per tree layout, epochs.
epochs=() grid_small=""
case "$size" in
shipped) n_vp=2000 n_oc=2000 n_test=1500 n_trees=20250 ;;
thesis) n_vp=18000 n_oc=18000 n_test=1500 n_trees=140000
    [ "$scenario" = wall ] && n_vp=58000 n_oc=58000 ;;
quick) n_vp=40 n_oc=20 n_test=20 n_trees=40 epochs=(--epochs 2) grid_small=1 ;;
esac
per_layout_train=100 per_layout_test=150
if [ "$size" = thesis ]; then per_layout_train=1000; fi
if [ "$size" = quick ]; then per_layout_train=20 per_layout_test=10; fi
suffix=""
[ "$size" = shipped ] || suffix="-$size"

# Training sets carry the size in their name (shipped: none); tuning and test sets only
# their count. The experts' clearance in the training data (docs/DECISIONS.md): VP-STO
# 15 cm, iLQR to the truck 25 cm (none) / 15 cm (wall). Tuning and test sets keep the
# default expert settings.
vp_train=$data/$scenario-vpsto-c15$suffix
vp_tune=$data/$scenario-vpsto-tune$n_test
vp_test=$data/$scenario-vpsto-test$n_test
oc_cm=$([ "$scenario" = none ] && echo 25 || echo 15)
oc_clear=0.$oc_cm
oc_train=$data/$scenario-ilqr-c$oc_cm$suffix
oc_tune=$data/$scenario-ilqr-tune$n_test
oc_test=$data/$scenario-ilqr-test$n_test
if [ "$scenario" = trees ]; then
    vp_train=$data/trees-vpsto-train$suffix
    vp_tune=$data/trees-vpsto-tune$n_test
    vp_test=$data/trees-vpsto-test$n_test
fi
mkdir -p "$out/models"

if want data; then
    if [ "$scenario" = trees ]; then
        run generate --scenario trees --expert vpsto --count "$n_trees" --per-layout "$per_layout_train" --seed 1 --out "$vp_train"
        run generate --scenario trees --expert vpsto --count "$n_test" --per-layout "$per_layout_test" --seed 1001 --out "$vp_tune"
        run generate --scenario trees --expert vpsto --count "$n_test" --per-layout "$per_layout_test" --seed 3001 --out "$vp_test"
    else
        run generate --scenario "$scenario" --expert vpsto --count "$n_vp" --seed 1 --clearance 0.15 --out "$vp_train"
        run generate --scenario "$scenario" --expert vpsto --count "$n_test" --seed 1001 --out "$vp_tune"
        run generate --scenario "$scenario" --expert vpsto --count "$n_test" --seed 3001 --out "$vp_test"
        run generate --scenario "$scenario" --expert ilqr --count "$n_oc" --seed 1 --clearance "$oc_clear" --out "$oc_train"
        run generate --scenario "$scenario" --expert ilqr --count "$n_test" --seed 1001 --out "$oc_tune"
        run generate --scenario "$scenario" --expert ilqr --count "$n_test" --seed 3001 --out "$oc_test"
    fi
fi

# The thesis' chosen nets: via-point 1×128 / 2×128 / 5×128, control 3×128 (none) and 3×128
# (wall; the thesis chose 3×512, our sweep finds 3×128 as good). At the thesis' data size
# the none via-point net is 1×512: the best cell of the t44 sweep on the tuning set, also
# over seeds 1–3 (docs/REPRODUCTION.md "The none nets at the thesis' data size").
case "$scenario" in
none) vp_arch=(1 128) vp_epochs=(--epochs 25)
    [ "$size" = thesis ] && vp_arch=(1 512) ;;
wall) vp_arch=(2 128) vp_epochs=(--epochs 50) ;;
trees) vp_arch=(5 128) vp_epochs=(--epochs 50) ;;
esac
oc_epochs=(--epochs 50)
# The shipped control nets' training seeds: none seed 3 (the best of seeds 1–3 on the tuning
# set, docs/REPRODUCTION.md "Training seeds"), wall seed 1.
oc_seed=$([ "$scenario" = none ] && echo 3 || echo 1)
if [ -n "$grid_small" ]; then vp_epochs=("${epochs[@]}") oc_epochs=("${epochs[@]}"); fi
vp_model=$out/models/via-point-$scenario.safetensors
oc_model=$out/models/control-$scenario.safetensors
if want train; then
    [ -f "$vp_model" ] || run train "${split[@]}" --data "$vp_train" --policy via-point --layers "${vp_arch[0]}" --width "${vp_arch[1]}" \
        "${vp_epochs[@]}" --seed 1 --out "$vp_model"
    if [ "$scenario" != trees ]; then
        [ -f "$oc_model" ] || run train "${split[@]}" --data "$oc_train" --policy control --layers 3 --width 128 "${oc_epochs[@]}" \
            --seed "$oc_seed" --out "$oc_model"
    fi
fi

# The chosen nets on the tuning set (what the choices saw) and on the test set (reported).
if want eval; then
    [ -f "$out/$scenario-vp-tune/report.md" ] || run eval --model "$vp_model" --test "$vp_tune" --report "$out/$scenario-vp-tune"
    [ -f "$out/$scenario-vp/report.md" ] || run eval --model "$vp_model" --test "$vp_test" --report "$out/$scenario-vp"
    if [ "$scenario" != trees ]; then
        [ -f "$out/$scenario-oc-tune/report.md" ] || run eval --model "$oc_model" --test "$oc_tune" --report "$out/$scenario-oc-tune"
        [ -f "$out/$scenario-oc/report.md" ] || run eval --model "$oc_model" --test "$oc_test" --report "$out/$scenario-oc"
    fi
fi

# Net-size sweeps in the thesis' grids (Tables 4.4–4.8).
if want sweep; then
    if [ -n "$grid_small" ]; then
        vp_grid=(--layers 1 --widths 32) oc_grid=(--layers 2 --widths 32)
    else
        case "$scenario" in
        none) vp_grid=(--layers 1,2,3 --widths 32,128,512) oc_grid=(--layers 2,3 --widths 32,128,512) ;;
        wall) vp_grid=(--layers 1,2,3 --widths 32,128,512) oc_grid=(--layers 2,3,4 --widths 32,128,512) ;;
        trees) vp_grid=(--layers 2,3,4,5 --widths 128,512,1024) ;;
        esac
    fi
    table_vp=$(case "$scenario" in none) echo t44 ;; wall) echo t46 ;; trees) echo t48 ;; esac)
    run sweep "${split[@]}" --data "$vp_train" --test "$vp_tune" "${vp_grid[@]}" "${epochs[@]}" --out "$out/$table_vp"
    if [ "$scenario" != trees ]; then
        table_oc=$([ "$scenario" = none ] && echo t45 || echo t47)
        run sweep "${split[@]}" --data "$oc_train" --test "$oc_tune" "${oc_grid[@]}" "${epochs[@]}" --out "$out/$table_oc"
    fi
fi

# Optimiser comparison (Fig. 4.4) and amount of training data (Fig. 4.9): scenario none.
if want studies && [ "$scenario" = none ]; then
    run sweep "${split[@]}" --data "$vp_train" --layers 1 --widths 128 --optimizers adam,sgd "${epochs[@]}" --out "$out/opt"
    fractions=$(python3 -c "n=$n_vp; print(','.join(str(max(1, n * k // 8)) for k in (1, 2, 4, 8)))")
    run sweep "${split[@]}" --data "$vp_train" --test "$vp_tune" --layers 1 --widths 128 --train-trajectories "$fractions" "${epochs[@]}" --out "$out/data"
fi

# Robustness (§4.2.2): grapple mass × 2.5, centre of gravity moved 16 cm; the wall control
# net and the iLQR expert (success within 90 steps) on the nominal and the modified crane.
if want robust && [ "$scenario" = wall ]; then
    limit=(--rerun-expert 300)
    if [ -n "$grid_small" ]; then limit=(--limit 5 --rerun-expert 5); fi
    [ -f "$out/nominal-wall-oc/report.md" ] || run eval --model "$oc_model" --test "$oc_test" --report "$out/nominal-wall-oc" \
        --until-goal 90 --expert-step-cap 90 "${limit[@]}"
    [ -f "$out/robust-wall-oc/report.md" ] || run --crane docs/reproduction/robust-crane/crane.toml eval --model "$oc_model" \
        --test "$oc_test" --report "$out/robust-wall-oc" --until-goal 90 --expert-step-cap 90 "${limit[@]}"
fi
# The chosen cells trained with seeds 1, 2 and 3 (the shipped nets': seed 1, none control 3),
# each evaluated on the tuning and the test set; `seeds.md` has the rates with their
# Wilson 95 % intervals and mean ± sd over the seeds beside the shipped net's.
if want seeds; then
    mkdir -p "$out/seeds"
    cells=("vp:$vp_train:$vp_tune:$vp_test:via-point:${vp_arch[0]}:${vp_arch[1]}:${vp_epochs[*]:-}")
    [ "$scenario" = trees ] || cells+=("oc:$oc_train:$oc_tune:$oc_test:control:3:128:${oc_epochs[*]:-}")
    for cell in "${cells[@]}"; do
        IFS=: read -r tag train tune test policy layers width ep <<<"$cell"
        for seed in 1 2 3; do
            m=$out/seeds/$tag-seed$seed.safetensors
            # shellcheck disable=SC2086
            [ -f "$m" ] || run train "${split[@]}" --data "$train" --policy "$policy" --layers "$layers" --width "$width" $ep --seed "$seed" --out "$m"
            [ -f "$out/seeds/$tag-seed$seed-tune/summary.json" ] || run eval --model "$m" --test "$tune" --report "$out/seeds/$tag-seed$seed-tune"
            [ -f "$out/seeds/$tag-seed$seed-test/summary.json" ] || run eval --model "$m" --test "$test" --report "$out/seeds/$tag-seed$seed-test"
        done
        shipped=assets/models/$policy-$scenario.safetensors
        for set in tune test; do
            d=$out/seeds/$tag-shipped-$set
            src=$([ "$set" = tune ] && echo "$tune" || echo "$test")
            [ -f "$d/summary.json" ] || run eval --model "$shipped" --test "$src" --report "$d"
        done
    done
    python3 scripts/seeds-table.py "$out/seeds" >"$out/seeds/seeds.md"
    echo "reproduce.sh: wrote $out/seeds/seeds.md"
fi

# The hybrid planners against their cold experts on the test set (same problems, same run).
if want hybrid; then
    [ -f "$out/$scenario-vpsto-hybrid/summary.json" ] || run eval --planner vpsto-hybrid --test "$vp_test" --report "$out/$scenario-vpsto-hybrid"
    if [ "$scenario" != trees ]; then
        [ -f "$out/$scenario-oc-hybrid/summary.json" ] || run eval --planner oc-hybrid --test "$oc_test" --report "$out/$scenario-oc-hybrid"
    fi
fi
echo "reproduce.sh: $scenario ($size) done; reports under $out"
