#!/usr/bin/env bash
# Renders caustic's versions of the report's figures 10-22 (scenes/report/) into
# docs/report/, records every render's time in docs/report/times.json and times.md, and
# rewrites the table of times in docs/report.md (between its "times:begin" and
# "times:end" markers). One command, run from anywhere in the checkout:
#
#   docs/report/make.sh
#
# Environment (all optional):
#   CAUSTIC=path     the binary to use (default: target/release/caustic, built first)
#   OUT=dir          where the images and times go (default: docs/report, or
#                    /tmp/caustic-report-smoke with SPP_DIV); docs/report.md is only
#                    rewritten by a full run into docs/report
#   SPP_DIV=n        divide every sample count by n (at least 1 spp): a quick smoke test,
#                    e.g. SPP_DIV=64 docs/report/make.sh
#   WIDTH, HEIGHT    image size (default 320x240, the scenes' own)
#   ONLY="10 15"     render only these figures (times.json then holds only them; the
#                    table in docs/report.md is not rewritten)
set -euo pipefail
TIMEFORMAT='%U %S' # user and system CPU seconds of each render

root=$(cd "$(dirname "$0")/../.." && pwd)
cd "$root"

spp_div=${SPP_DIV:-1}
if [[ $spp_div == 1 ]]; then
    out=${OUT:-docs/report}
else
    out=${OUT:-/tmp/caustic-report-smoke} # never over the committed images
fi
width=${WIDTH:-320}
height=${HEIGHT:-240}
only=${ONLY:-}

if [[ -z ${CAUSTIC:-} ]]; then
    cargo build --release --quiet
    bin=target/release/caustic
else
    bin=$CAUSTIC
fi
mkdir -p "$out"
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT

# One row per image: figure | file | scene | integrator | spp | variant | report's spp | report's time
# The variant is a sed script applied to the scene (into a temporary copy) to change its
# [photon] settings; "-" for none. Figure 16's left panel is figure 18's image.
figures=(
    "10|fig10-path-49spp.png|fig10-12-glass-and-diffuse-spheres|path|49|-|49|10 min"
    "11|fig11-path-1024spp.png|fig10-12-glass-and-diffuse-spheres|path|1024|-|1024|1 h 30 min"
    "12|fig12-path-3600spp.png|fig10-12-glass-and-diffuse-spheres|path|3600|-|3600|5 h 30 min"
    "13|fig13-glossy-reflection-1024spp.png|fig13-glossy-reflection|path|1024|-|1024|1 h 25 min"
    "14|fig14-glossy-refraction-1024spp.png|fig14-glossy-refraction|path|1024|-|1024|2 h 5 min"
    "15|fig15-photons-10000.png|fig15-18-photon-maps|photons|-|-|-|not given"
    "16|fig16-photon-final-gathering-64spp.png|fig15-18-photon-maps|photon|64|s/^gather_rays = 0\$/gather_rays = 8/|not given|not given"
    "17|fig17-photon-map-k10-64spp.png|fig15-18-photon-maps|photon|64|s/^global_k = 50\$/global_k = 10/;s/^caustic_k = 50\$/caustic_k = 10/|not given|not given"
    "18|fig18-photon-map-k50-64spp.png|fig15-18-photon-maps|photon|64|-|not given|not given"
    "19|fig19-whitted-1024spp.png|fig19-20-whitted-vs-monte-carlo|whitted|1024|-|1024|25 min"
    "20|fig20-path-1024spp.png|fig19-20-whitted-vs-monte-carlo|path|1024|-|1024|50 min"
    "21|fig21-path-1024spp.png|fig21-22-caustics|path|1024|-|1024|1 h 5 min"
    "22|fig22-photon-128spp.png|fig21-22-caustics|photon|128|-|1024|1 h 40 min"
)

json_str() { # a JSON string (the values here have no control characters)
    local s=${1//\\/\\\\}
    printf '"%s"' "${s//\"/\\\"}"
}

cpu=$(grep -m1 'model name' /proc/cpuinfo | sed 's/.*: //')
cores=$(nproc)
commit=$(git rev-parse --short HEAD)
git diff --quiet HEAD -- src Cargo.toml Cargo.lock scenes || commit="$commit+changes"
started=$(date -u +%Y-%m-%dT%H:%M:%SZ)
echo "caustic $commit on $cpu, $cores cores; ${width}x${height}; load average $(cut -d' ' -f1-3 /proc/loadavg)"

rows=()
total_start=$(date +%s.%N)
for entry in "${figures[@]}"; do
    IFS='|' read -r fig file scene integ spp variant rspp rtime <<<"$entry"
    if [[ -n $only && " $only " != *" $fig "* ]]; then
        continue
    fi
    src="scenes/report/$scene.toml"
    if [[ $variant != - ]]; then
        sed "$variant" "$src" >"$tmp/$scene-$fig.toml"
        if cmp -s "$src" "$tmp/$scene-$fig.toml"; then
            echo "figure $fig: the variant '$variant' changed nothing in $src" >&2
            exit 1
        fi
        src="$tmp/$scene-$fig.toml"
    fi
    load=$(cut -d' ' -f1 /proc/loadavg)
    t0=$(date +%s.%N)
    if [[ $integ == photons ]]; then
        # The report's figure 15: 10 000 photons, global (white) and shadow (red) photons;
        # caustic draws its caustic photons too (cyan).
        { time "$bin" photons "$src" --photons 10000 --shadow-photons --max-drawn 0 -o "$out/$file" 2>"$tmp/log"; } 2>"$tmp/time"
        spp_used=-
        render_s=null
        build_s=null
        dropped=0
    else
        spp_used=$(((spp + spp_div - 1) / spp_div))
        { time "$bin" render "$src" --integrator "$integ" --spp "$spp_used" \
            --width "$width" --height "$height" -o "$out/$file" 2>"$tmp/log"; } 2>"$tmp/time"
        line=$(tr '\r' '\n' <"$tmp/log" | grep -E "^$integ [0-9]+x[0-9]+ [0-9]+ spp" | tail -1)
        render_s=$(sed -E 's/.* spp: ([0-9.]+) s .*/\1/' <<<"$line")
        build_s=$(sed -E 's/.*\(scene build ([0-9.]+) s\).*/\1/' <<<"$line")
        dropped=$(sed -nE 's/.*\(([0-9]+) NaN\/Inf samples dropped\).*/\1/p' <<<"$line")
        dropped=${dropped:-0}
    fi
    t1=$(date +%s.%N)
    wall_s=$(printf '%.2f' "$(echo "$t1 - $t0" | bc)")
    cpu_s=$(awk '{ printf "%.2f", $1 + $2 }' "$tmp/time")
    cores_used=$(awk -v c="$cpu_s" -v w="$wall_s" 'BEGIN { printf "%.2f", (w > 0 ? c / w : 0) }')
    bytes=$(stat -c %s "$out/$file")
    printf 'figure %-3s %-40s %-8s %5s spp  render %8s s  wall %8s s  CPU %8s s  load %s  %s KB\n' \
        "$fig" "$file" "$integ" "$spp_used" "$render_s" "$wall_s" "$cpu_s" "$load" "$((bytes / 1024))"
    if [[ $dropped != 0 ]]; then
        echo "  warning: $dropped NaN/Inf samples dropped" >&2
    fi
    rows+=("$fig|$file|$scene|$integ|$spp_used|$variant|$render_s|$build_s|$wall_s|$load|$bytes|$dropped|$rspp|$rtime|$cpu_s|$cores_used")
done
total_s=$(printf '%.0f' "$(echo "$(date +%s.%N) - $total_start" | bc)")
total_cpu_s=0
for row in "${rows[@]}"; do
    IFS='|' read -r _ _ _ _ _ _ _ _ _ _ _ _ _ _ cpu_s _ <<<"$row"
    total_cpu_s=$(echo "$total_cpu_s + $cpu_s" | bc)
done
total_cpu_s=$(printf '%.0f' "$total_cpu_s")
echo "total: $total_s s wall, $total_cpu_s s CPU"

# ---- times.json
{
    printf '{\n'
    printf '  "machine": {"cpu": %s, "cores": %s},\n' "$(json_str "$cpu")" "$cores"
    printf '  "caustic_commit": %s,\n' "$(json_str "$commit")"
    printf '  "started": %s,\n' "$(json_str "$started")"
    printf '  "resolution": [%s, %s],\n' "$width" "$height"
    printf '  "spp_divisor": %s,\n' "$spp_div"
    printf '  "total_wall_s": %s,\n' "$total_s"
    printf '  "total_cpu_s": %s,\n' "$total_cpu_s"
    printf '  "images": [\n'
    n=${#rows[@]}
    for i in "${!rows[@]}"; do
        IFS='|' read -r fig file scene integ spp variant render_s build_s wall_s load bytes dropped rspp rtime cpu_s cores_used <<<"${rows[$i]}"
        [[ $spp == - ]] && spp=null
        printf '    {"figure": %s, "file": %s, "scene": %s, "integrator": %s, "spp": %s, ' \
            "$fig" "$(json_str "$file")" "$(json_str "scenes/report/$scene.toml")" "$(json_str "$integ")" "$spp"
        printf '"scene_change": %s, "render_s": %s, "setup_s": %s, "wall_s": %s, ' \
            "$(if [[ $variant == - ]]; then echo null; else json_str "$variant"; fi)" "$render_s" "$build_s" "$wall_s"
        printf '"cpu_s": %s, "cores_used": %s, ' "$cpu_s" "$cores_used"
        printf '"load_average_at_start": %s, "png_bytes": %s, "nan_samples_dropped": %s, ' "$load" "$bytes" "$dropped"
        printf '"report_spp": %s, "report_time": %s}' "$(json_str "$rspp")" "$(json_str "$rtime")"
        if ((i + 1 < n)); then printf ',\n'; else printf '\n'; fi
    done
    printf '  ]\n}\n'
} >"$out/times.json"

# ---- times.md: the table, also copied into docs/report.md
fmt_time() { # seconds -> "12.3 s" or "4 min 05 s"
    if [[ $1 == null ]]; then
        echo "-"
        return
    fi
    local s
    s=$(printf '%.0f' "$1")
    if ((s < 60)); then printf '%.1f s' "$1"; else printf '%d min %02d s' $((s / 60)) $((s % 60)); fi
}
ours_time() { # integrator render_s build_s wall_s -> the time as the table shows it
    if [[ $1 == photons ]]; then
        echo "$(fmt_time "$4") (whole command)"
    elif [[ $1 == photon ]]; then
        echo "$(fmt_time "$2") + $(fmt_time "$3") photon pass"
    else
        fmt_time "$2"
    fi
}
{
    echo "| figure | image | integrator | ours: spp | ours: time | CPU use | report: spp | report: time |"
    echo "| --- | --- | --- | --- | --- | --- | --- | --- |"
    for row in "${rows[@]}"; do
        IFS='|' read -r fig file scene integ spp variant render_s build_s wall_s load bytes dropped rspp rtime cpu_s cores_used <<<"$row"
        printf '| %s | `%s` | %s | %s | %s | %s of %s cores | %s | %s |\n' "$fig" "$file" "$integ" "$spp" \
            "$(ours_time "$integ" "$render_s" "$build_s" "$wall_s")" "$cores_used" "$cores" "$rspp" "$rtime"
    done
    echo
    echo "Ours: ${width}x${height}, caustic $commit, $cpu ($cores cores), started $started;" \
        "the whole script took $(fmt_time "$total_s") ($(fmt_time "$total_cpu_s") of CPU)." \
        "CPU use is each render's CPU time over its wall time: below $cores, the machine was shared."
} >"$out/times.md"

# ---- docs/report.md: the table between <!-- times:begin --> and <!-- times:end -->, and
# each figure's time between <!-- time:FIG --> and <!-- /time -->
if [[ $out == docs/report && -z $only && $spp_div == 1 && -f docs/report.md ]]; then
    awk -v table="$out/times.md" '
        /<!-- times:begin -->/ { print; while ((getline line < table) > 0) print line; skip = 1; next }
        /<!-- times:end -->/ { skip = 0 }
        !skip { print }
    ' docs/report.md >"$tmp/report.md"
    for row in "${rows[@]}"; do
        IFS='|' read -r fig file scene integ spp variant render_s build_s wall_s load bytes dropped rspp rtime cpu_s cores_used <<<"$row"
        text=$(ours_time "$integ" "$render_s" "$build_s" "$wall_s")
        [[ $spp != - ]] && text="$text at $spp spp"
        text="$text, ${width}x${height}"
        sed -i "s|<!-- time:$fig -->[^<]*<!-- /time -->|<!-- time:$fig -->$text<!-- /time -->|g" "$tmp/report.md"
    done
    cp "$tmp/report.md" docs/report.md
fi
echo "wrote $out/times.json, $out/times.md"
