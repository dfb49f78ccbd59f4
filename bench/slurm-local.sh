#!/usr/bin/env bash
# Runs docs/farm.md's Slurm and GNU parallel recipes for real: a one-node Slurm cluster on
# the loopback address (munged, slurmctld and slurmd, one slot per core, accounting off),
# the job array and merge job of the docs for a path-traced and a photon-mapped scene with
# 1, 2 and 4 parts (timed, and checked bit for bit against the whole render with cmp), then
# the faults: a part stopped by `scancel --signal=TERM` half-way, a part that runs past its
# time limit, a caustic killed with SIGKILL, and a merge run while a part is missing. Last,
# docs/farm.md's GNU parallel recipe, timed and checked the same way. Stops everything it
# started (by process id) on the way out, whatever happens.
#
# The scripts it submits are extracted from docs/farm.md's fenced blocks (the `# file: NAME`
# line names them), so the docs are what is tested.
#
# Usage (as root; installs slurm-wlm, munge and parallel with apt-get if they are missing):
#   bench/slurm-local.sh
# Environment: WORK (scratch directory, default /tmp/caustic-farm, emptied first), CAUSTIC
# (the binary, default target/release/caustic, built if missing), PATH_SPP, PHOTON_SPP,
# FAULT_SPP (sample counts), PORT (slurmctld's port; slurmd uses PORT+1). A bench script, run
# by hand: not part of `cargo test` or CI.
set -euo pipefail
shopt -s inherit_errexit

ROOT=$(cd "$(dirname "$0")/.." && pwd)
WORK=${WORK:-/tmp/caustic-farm}
CAUSTIC=${CAUSTIC:-$ROOT/target/release/caustic}
PATH_SPP=${PATH_SPP:-128}
PHOTON_SPP=${PHOTON_SPP:-32}
# The time-limit fault needs a part that renders for more than Slurm's shortest limit (one
# minute, enforced every 30 s): one part of FAULT_SPP takes about two minutes on one core.
FAULT_SPP=${FAULT_SPP:-1536}
PORT=${PORT:-16817}
SLOTS=$(nproc)
SCENE_SRC=$ROOT/scenes/cornell-spheres.toml

log() { printf '%s  %s\n' "$(date +%T)" "$*"; }
fail() {
  log "FAIL: $*" >&2
  exit 1
}
now() { date +%s.%N; }
# The 1-minute load average: the machine may be shared.
load() { cut -d' ' -f1 /proc/loadavg; }
mtime() { stat -c %.9Y "$1"; }
# calc EXPR: floating-point arithmetic.
calc() { awk "BEGIN { printf \"%.2f\", $1 }"; }
# The samples_done a render state records (0 when there is no state yet).
samples() { { grep -a -m1 '^samples_done' "$1" 2>/dev/null || echo 0; } | tr -dc 0-9; }
# The render seconds a render state records.
state_seconds() { grep -a -m1 '^seconds' "$1" | sed 's/[^0-9.]//g'; }

# ---------------------------------------------------------------------------------------
# Packages and the caustic binary.
missing=()
command -v slurmctld >/dev/null || missing+=(slurm-wlm)
command -v munged >/dev/null || missing+=(munge)
command -v parallel >/dev/null || missing+=(parallel)
if [ ${#missing[@]} -gt 0 ]; then
  [ "$(id -u)" -eq 0 ] || fail "need root to install ${missing[*]}"
  log "installing ${missing[*]}"
  apt-get update -q
  DEBIAN_FRONTEND=noninteractive apt-get install -y -q "${missing[@]}"
fi
if [ ! -x "$CAUSTIC" ]; then
  log "building caustic"
  (cd "$ROOT" && nice -n 19 cargo build --release -p caustic)
fi
CAUSTIC=$(cd "$(dirname "$CAUSTIC")" && pwd)/$(basename "$CAUSTIC")

# ---------------------------------------------------------------------------------------
# The scratch directory; a run still going there is refused rather than disturbed.
for pidfile in "$WORK"/pids/*; do
  [ -f "$pidfile" ] || continue
  if kill -0 "$(cat "$pidfile")" 2>/dev/null; then
    fail "$WORK holds a running cluster ($(basename "$pidfile") pid $(cat "$pidfile")); stop it first"
  fi
done
rm -rf "$WORK"
mkdir -p "$WORK"/{pids,state,spool,docs,bin}

# The docs' scripts: every fenced block of docs/farm.md with a `# file: NAME` line.
awk -v dir="$WORK/docs" '
  /^```/ { if (inblock) { if (name != "") { printf "%s", body > (dir "/" name); close(dir "/" name) }
                          inblock = 0 } else { inblock = 1; body = ""; name = "" } next }
  inblock { body = body $0 "\n"; if (match($0, /^# file: [^ ]+/)) name = substr($0, 9, RLENGTH - 8) }
' "$ROOT/docs/farm.md"
for f in render.sbatch submit.sh merge-now.sh parallel.sh; do
  [ -s "$WORK/docs/$f" ] || fail "docs/farm.md has no block with '# file: $f'"
done
chmod +x "$WORK"/docs/*
if command -v shellcheck >/dev/null; then
  shellcheck -s bash "$WORK"/docs/* || fail "the docs' scripts are not shellcheck-clean"
fi
log "extracted from docs/farm.md: $(cd "$WORK/docs" && echo *)"

# `caustic` on the jobs' PATH: the binary, at the lowest priority, with each start logged
# (the pid it keeps after exec, the time, the directory and the arguments).
cat >"$WORK/bin/caustic" <<EOF
#!/bin/bash
printf '%s %s %s %s\n' "\$\$" "\$(date +%s.%N)" "\$PWD" "\$*" >>"$WORK/calls.log"
exec nice -n 19 "$CAUSTIC" "\$@"
EOF
chmod +x "$WORK/bin/caustic"
export PATH=$WORK/bin:$PATH
: >"$WORK/calls.log"

# ---------------------------------------------------------------------------------------
# The cluster.
export SLURM_CONF=$WORK/slurm.conf
cat >"$SLURM_CONF" <<EOF
ClusterName=caustic-bench
SlurmctldHost=localhost
SlurmctldAddr=127.0.0.1
SlurmctldPort=$PORT
SlurmdPort=$((PORT + 1))
AuthType=auth/munge
AuthInfo=socket=$WORK/munge.sock,cred_expire=5
SlurmUser=root
SlurmdUser=root
StateSaveLocation=$WORK/state
SlurmdSpoolDir=$WORK/spool
SlurmctldPidFile=$WORK/slurmctld.pid
SlurmdPidFile=$WORK/slurmd.pid
SlurmctldLogFile=$WORK/slurmctld.log
SlurmdLogFile=$WORK/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
SchedulerParameters=sched_interval=2,bf_interval=2
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/none
SlurmdParameters=config_overrides
KillWait=10
MinJobAge=3600
ReturnToService=2
NodeName=farm1 NodeHostname=localhost NodeAddr=127.0.0.1 CPUs=$SLOTS State=UNKNOWN
PartitionName=farm Nodes=farm1 Default=YES MaxTime=INFINITE State=UP
EOF
head -c 1024 /dev/urandom >"$WORK/munge.key"
chmod 400 "$WORK/munge.key"

stop_all() {
  local status=$?
  set +e
  if [ -f "$WORK/pids/slurmctld" ]; then
    # Cancelled parts stay cancelled (render.sbatch requeues only a running or timed-out one).
    mapfile -t jobs < <(squeue -h -o %A 2>/dev/null)
    if [ ${#jobs[@]} -gt 0 ]; then
      scancel "${jobs[@]}" 2>/dev/null
      for _ in $(seq 60); do
        [ -z "$(squeue -h -o %A 2>/dev/null)" ] && break
        sleep 0.5
      done
      mapfile -t jobs < <(squeue -h -o %A 2>/dev/null)
      [ ${#jobs[@]} -eq 0 ] || scancel --signal=KILL --full "${jobs[@]}" 2>/dev/null
      sleep 2
    fi
  fi
  for name in slurmd slurmctld munged; do
    local pidfile=$WORK/pids/$name
    [ -f "$pidfile" ] || continue
    local pid
    pid=$(cat "$pidfile")
    if kill -0 "$pid" 2>/dev/null; then
      kill -TERM "$pid"
      for _ in $(seq 40); do
        kill -0 "$pid" 2>/dev/null || break
        sleep 0.25
      done
      kill -0 "$pid" 2>/dev/null && kill -KILL "$pid"
      wait "$pid" 2>/dev/null
    fi
    rm -f "$pidfile"
    log "stopped $name (pid $pid)"
  done
  exit "$status"
}
trap stop_all EXIT

port_busy() { (exec 3<>"/dev/tcp/127.0.0.1/$1") 2>/dev/null; }
for p in "$PORT" $((PORT + 1)); do
  port_busy "$p" && fail "port $p is in use; set PORT"
done

munged -F --force -S "$WORK/munge.sock" --key-file="$WORK/munge.key" \
  --pid-file="$WORK/munged.pid" --log-file="$WORK/munged.log" \
  --seed-file="$WORK/munged.seed" >"$WORK/munged.out" 2>&1 &
echo $! >"$WORK/pids/munged"
for _ in $(seq 50); do [ -S "$WORK/munge.sock" ] && break; sleep 0.1; done
[ -S "$WORK/munge.sock" ] || fail "munged did not start: $(cat "$WORK/munged.out")"
slurmctld -D -i -f "$SLURM_CONF" >"$WORK/slurmctld.out" 2>&1 &
echo $! >"$WORK/pids/slurmctld"
for _ in $(seq 100); do scontrol ping >/dev/null 2>&1 && break; sleep 0.1; done
scontrol ping >/dev/null 2>&1 || fail "slurmctld did not start: $(tail -5 "$WORK/slurmctld.log")"
# Jobs inherit slurmd's priority: the lowest, on this shared machine.
nice -n 19 slurmd -D -N farm1 -f "$SLURM_CONF" >"$WORK/slurmd.out" 2>&1 &
echo $! >"$WORK/pids/slurmd"
for _ in $(seq 100); do
  sinfo -h -o %t 2>/dev/null | grep -q idle && break
  sleep 0.2
done
sinfo -h -o %t | grep -q idle || fail "the node did not come up: $(tail -5 "$WORK/slurmd.log")"
log "cluster up: $(sinfo -h -o '%P %D node, %c cores, %t') (Slurm $(sinfo --version | cut -d' ' -f2))"

# ---------------------------------------------------------------------------------------
# Helpers for jobs.
field() { { scontrol -o show job "$1" 2>/dev/null | grep -o -E "(^| )$2=[^ ]*" | head -1 | cut -d= -f2; } || true; }
# Waits (at most $2 seconds) until no task of job $1 is pending or running.
wait_done() {
  local deadline=$(($(date +%s) + $2))
  while [ -n "$(squeue -h -j "$1" -o %i 2>/dev/null)" ]; do
    [ "$(date +%s)" -lt "$deadline" ] || fail "job $1 still queued after $2 s: $(squeue -h -j "$1")"
    sleep 0.2
  done
}
# Waits for job $1 to leave the queue and to have ended COMPLETED.
wait_completed() {
  wait_done "$1" "$2"
  local state
  state=$(field "$1" JobState)
  [ "$state" = COMPLETED ] || fail "job $1 ended $state: $(cat "slurm-$1.out" 2>/dev/null)"
}
# Waits until render state $1 holds at least $2 spp.
wait_samples() {
  local deadline=$(($(date +%s) + $3))
  while [ "$(samples "$1")" -lt "$2" ]; do
    [ "$(date +%s)" -lt "$deadline" ] || fail "$1 did not reach $2 spp in $3 s"
    sleep 0.05
  done
}
# The pid of the latest caustic started in directory $1 with arguments matching $2.
caustic_pid() { awk -v d="$1" -v a="$2" '$3 == d && index($0, a) { p = $1 } END { print p }' "$WORK/calls.log"; }
# The start time of that caustic.
caustic_start() { awk -v d="$1" -v a="$2" '$3 == d && index($0, a) { t = $2 } END { print t }' "$WORK/calls.log"; }
# A directory for one render of scene $2 (path or photon): scene.toml and the docs' scripts.
render_dir() {
  local dir=$WORK/$1
  mkdir -p "$dir"
  sed "s/^integrator = \"whitted\"/integrator = \"$2\"/" "$SCENE_SRC" >"$dir/scene.toml"
  grep -q "^integrator = \"$2\"" "$dir/scene.toml" || fail "cannot set the integrator in $SCENE_SRC"
  cp "$WORK"/docs/* "$dir/"
  echo "$dir"
}
# The whole render, one thread, outside Slurm: the reference and the baseline time.
# Prints "wall build render".
whole_render() {
  local dir=$1 spp=$2 threads=$3 t0 t1
  t0=$(now)
  (cd "$dir" && timed caustic render scene.toml --spp "$spp" --threads "$threads" \
    -o whole.exr -o whole.png)
  t1=$(now)
  echo "$(calc "$t1 - $t0") $(build_of "$dir/run.log") $(render_of "$dir/run.log") $(cat "$dir/run.cpu")"
}
# Runs a command in the current directory with its output in run.log and its CPU seconds
# (user + system) in run.cpu.
timed() {
  local TIMEFORMAT='%3U %3S' t
  t=$({ time "$@" >run.log 2>&1; } 2>&1) || fail "$* failed: $(cat run.log)"
  calc "$(echo "$t" | tr ' ' '+')" >run.cpu
}
# The scene build (load, BVH, photon pass) and render seconds of caustic's summary line.
build_of() { grep -E '^(path|photon) [0-9]+x[0-9]+ ' "$1" | sed -E 's/.*scene build ([0-9.]+) s.*/\1/'; }
render_of() { grep -E '^(path|photon) [0-9]+x[0-9]+ ' "$1" | sed -E 's/^[^:]*: ([0-9.]+) s.*/\1/'; }
bitexact() {
  local dir=$1 what=$2
  cmp "$dir/final.exr" "$3/whole.exr" || fail "$what: final.exr differs from the whole render"
  if [ -f "$dir/final.png" ]; then
    cmp "$dir/final.png" "$3/whole.png" || fail "$what: final.png differs from the whole render"
  fi
  log "$what: bit-exact (cmp final.exr whole.exr$([ -f "$dir/final.png" ] && echo '; final.png too'))"
}

# ---------------------------------------------------------------------------------------
# 1. Split renders on Slurm, timed: 1, 2 and 4 parts of one thread each on $SLOTS slots.
log "load average before the timed runs: $(cut -d' ' -f1-3 /proc/loadavg)"
declare -A REF_WALL REF_BUILD REF_RENDER REF_CPU
for scene in path photon; do
  spp=$PATH_SPP
  [ "$scene" = photon ] && spp=$PHOTON_SPP
  ref=$(render_dir "ref-$scene" "$scene")
  res=$(whole_render "$ref" "$spp" 1)
  read -r w b r c <<<"$res"
  REF_WALL[$scene]=$w REF_BUILD[$scene]=$b REF_RENDER[$scene]=$r REF_CPU[$scene]=$c
  log "$scene, whole render, 1 thread, $spp spp: wall $w s, CPU $c s (load, BVH$([ "$scene" = photon ] && echo ', photon pass') $b s; render $r s)"
  for n in 1 2 4; do
    dir=$(render_dir "slurm-$scene-$n" "$scene")
    cd "$dir"
    t0=$(now)
    out=$(PARTS=$n CPUS=1 SPP=$spp bash submit.sh)
    jobid=$(echo "$out" | sed -E 's/parts: job ([0-9]+),.*/\1/')
    merge=$(echo "$out" | sed -E 's/.*merge: job ([0-9]+)/\1/')
    wait_completed "$merge" 600
    t1=$(mtime final.exr)
    wall=$(calc "$t1 - $t0")
    setups="" renders="" rsum=0 ssum=0
    for i in $(seq "$n"); do
      start=$(caustic_start "$dir" "--part $i/$n")
      end=$(mtime "parts/part$i.cstate")
      rs=$(state_seconds "parts/part$i.cstate")
      su=$(calc "$end - $start - $rs")
      setups+="${setups:+ }$su" renders+="${renders:+ }$(calc "$rs")"
      rsum=$(calc "$rsum + $rs") ssum=$(calc "$ssum + $su")
    done
    waves=$(((n + SLOTS - 1) / SLOTS))
    model=$(calc "$waves * (${REF_BUILD[$scene]} + ${REF_RENDER[$scene]} / $n)")
    [ "$n" = 1 ] && one=$wall
    log "$scene, Slurm, $n part(s) on $SLOTS slots: wall $wall s (submit to merged image; speed-up $(calc "${REF_WALL[$scene]} / $wall")x over the whole render, $(calc "$one / $wall")x over 1 part; load $(load)); per part: setup $setups s, render $renders s; split overhead $(calc "$ssum - ${REF_BUILD[$scene]}") s of setup, $(calc "$rsum - ${REF_RENDER[$scene]}") s of render; model ceil($n/$SLOTS) x (build + render/$n) = $model s"
    bitexact "$dir" "$scene, Slurm, $n part(s)" "$ref"
    for i in $(seq "$n"); do
      [ "$(field "${jobid}_$i" Restarts)" = 0 ] || fail "part $i was restarted in a run without faults"
    done
    cd "$WORK"
  done
done

# The CPU cost of the split, part by part, one part at a time, outside Slurm: CPU seconds
# do not depend on what else the machine runs, as wall time on this shared machine does.
for scene in path photon; do
  spp=$PATH_SPP
  [ "$scene" = photon ] && spp=$PHOTON_SPP
  dir=$(render_dir "cpu-$scene" "$scene")
  cd "$dir"
  for n in 2 4; do
    cpu=0 builds=""
    for i in $(seq "$n"); do
      timed caustic render scene.toml --spp "$spp" --part "$i/$n" --threads 1 -o part.cstate
      cpu=$(calc "$cpu + $(cat run.cpu)")
      builds+="${builds:+ }$(build_of run.log)"
    done
    log "$scene, CPU, $n parts one after another: $cpu s in all (whole render ${REF_CPU[$scene]} s: split overhead $(calc "$cpu - ${REF_CPU[$scene]}") s); scene build per part: $builds s"
  done
  cd "$WORK"
done

# ---------------------------------------------------------------------------------------
# 2. Faults. `timeout`: one part with a one-minute limit, which it runs past; `faults`: four
# parts, the first stopped by SIGTERM half-way, the second's caustic killed by SIGKILL
# half-way, and a merge run while the third is missing. Both are the same render, so the
# one whole render (made last) checks both.
tdir=$(render_dir timeout path)
fdir=$(render_dir faults path)
cd "$tdir"
out=$(SBATCH_TIMELIMIT=1 PARTS=1 CPUS=1 SPP=$FAULT_SPP bash submit.sh)
tjob=$(echo "$out" | sed -E 's/parts: job ([0-9]+),.*/\1/')
tmerge=$(echo "$out" | sed -E 's/.*merge: job ([0-9]+)/\1/')
log "timeout: submitted $FAULT_SPP spp as 1 part with a 1-minute time limit (job $tjob, merge $tmerge)"
cd "$fdir"
out=$(PARTS=4 CPUS=1 SPP=$FAULT_SPP bash submit.sh)
fjob=$(echo "$out" | sed -E 's/parts: job ([0-9]+),.*/\1/')
fmerge=$(echo "$out" | sed -E 's/.*merge: job ([0-9]+)/\1/')
log "faults: submitted $FAULT_SPP spp as 4 parts (job $fjob, merge $fmerge)"

# (1) SIGTERM half-way through part 1.
half=$((FAULT_SPP / 2))
wait_samples parts/part1.cstate "$half" 600
before=$(samples parts/part1.cstate)
# Slurm 22.05 delivers the signal at once, but may answer "Job can not be altered now, try
# again later" for an array task; scancel then retries every few seconds, which would
# signal the requeued task again when it runs: stop scancel before its first retry (5 s).
timeout 4 scancel --signal=TERM --full "${fjob}_1" || true
log "fault 1: scancel --signal=TERM --full ${fjob}_1 at $before of $FAULT_SPP spp"
for _ in $(seq 200); do
  [ "$(field "${fjob}_1" Restarts)" = 1 ] && break
  sleep 0.1
done
[ "$(field "${fjob}_1" Restarts)" = 1 ] || fail "part 1 was not requeued after SIGTERM"
term_at=$(samples parts/part1.cstate)
[ "$term_at" -ge "$before" ] || fail "part 1's state went back from $before to $term_at spp"
[ "$term_at" -lt "$FAULT_SPP" ] || fail "part 1 finished before the SIGTERM reached it"
log "fault 1: part 1 stopped and requeued itself; its state holds $term_at spp: $(grep -a 'requeueing' "slurm-${fjob}_1.out" | tail -1)"

# (3) SIGKILL half-way through part 2: no state is written after the last pass.
wait_samples parts/part2.cstate "$half" 600
pid=$(caustic_pid "$fdir" "--part 2/4")
prev_m=$(mtime parts/part2.cstate)
prev_s=$(samples parts/part2.cstate)
# Wait for the next pass to be written, to know how long a pass takes here.
while [ "$(samples parts/part2.cstate)" = "$prev_s" ]; do sleep 0.02; done
last_m=$(mtime parts/part2.cstate)
pass_time=$(calc "$last_m - $prev_m")
sleep "$(calc "$pass_time / 2")"
kill_s=$(samples parts/part2.cstate)
kill_t=$(now)
kill -KILL "$pid"
log "fault 3: kill -KILL $pid (caustic of part 2) at $kill_s of $FAULT_SPP spp, $(calc "$kill_t - $(mtime parts/part2.cstate)") s after its last pass was written (a pass takes $pass_time s)"
for _ in $(seq 200); do
  [ "$(field "${fjob}_2" Restarts)" = 1 ] && break
  sleep 0.1
done
[ "$(field "${fjob}_2" Restarts)" = 1 ] || fail "part 2 was not requeued after SIGKILL"
kill_at=$(samples parts/part2.cstate)
[ "$kill_at" -ge "$kill_s" ] || fail "part 2's state went back from $kill_s to $kill_at spp across the kill"
lost=$(calc "$kill_t - $(mtime parts/part2.cstate)")
awk "BEGIN { exit !($lost <= 2 * $pass_time + 0.5) }" ||
  fail "part 2 lost $lost s of work, more than the pass in progress ($pass_time s a pass)"
log "fault 3: part 2 requeued itself; its state holds $kill_at spp, the work lost is the pass in progress ($lost s): $(grep -a 'requeueing' "slurm-${fjob}_2.out" | tail -1)"

# Both resume from their states (never from the start) and the merge runs by itself.
raised=""
raise_time_limit() {
  # Once the timed-out part is requeued, give it time to finish (else it times out and is
  # requeued again every minute, each time resuming, which takes longer but also works).
  if [ -z "$raised" ] && [ "$(field "${tjob}_1" Restarts)" -ge 1 ]; then
    scontrol update JobId="${tjob}_1" TimeLimit=30
    raised=1
    log "fault 2: the part ran past its 1-minute limit and was requeued; its limit is now 30 minutes"
  fi
}
while [ -n "$(squeue -h -j "$fjob" -o %i)" ]; do
  [ "$(samples parts/part1.cstate)" -ge "$term_at" ] || fail "part 1 restarted from scratch"
  [ "$(samples parts/part2.cstate)" -ge "$kill_at" ] || fail "part 2 restarted from scratch"
  raise_time_limit
  sleep 0.02
done
grep -q -- "$fdir render --resume parts/part1.cstate" "$WORK/calls.log" || fail "part 1 was not resumed"
grep -q -- "$fdir render --resume parts/part2.cstate" "$WORK/calls.log" || fail "part 2 was not resumed"
wait_completed "$fmerge" 600
log "faults: parts 1 and 2 resumed from their states (caustic render --resume), the merge (job $fmerge) ran"

# (4) A merge while a part is missing.
mv parts/part3.cstate part3.aside
mkdir good
mv final.exr final.png good/
m=$(bash merge-now.sh)
wait_done "$m" 120
[ "$(field "$m" JobState)" = FAILED ] || fail "the merge without part 3 ended $(field "$m" JobState)"
[ "$(field "$m" ExitCode)" = 2:0 ] || fail "the merge without part 3 exited $(field "$m" ExitCode), not 2"
grep -q 'missing parts: 3/4' "slurm-$m.out" || fail "the merge's message does not name part 3: $(cat "slurm-$m.out")"
[ ! -e final.exr ] || fail "the merge without part 3 wrote final.exr"
log "fault 4: merge job $m without part 3: $(field "$m" JobState), exit $(field "$m" ExitCode), no image written: $(cat "slurm-$m.out")"
mv part3.aside parts/part3.cstate
mv good/final.exr good/final.png .

# (2) The part that ran past its time limit.
cd "$tdir"
deadline=$(($(date +%s) + 900))
while [ -n "$(squeue -h -j "$tjob" -o %i)" ]; do
  [ "$(date +%s)" -lt "$deadline" ] || fail "the timed-out part is still queued after 15 minutes"
  raise_time_limit
  sleep 0.2
done
# A run that ends past its limit is marked TIMEOUT even when caustic finished in time.
state=$(field "${tjob}_1" JobState)
[ "$(samples parts/part1.cstate)" = "$FAULT_SPP" ] || fail "the timed-out part ended $state, unfinished"
restarts=$(field "${tjob}_1" Restarts)
[ "$restarts" -ge 1 ] || fail "the part finished within its time limit; raise FAULT_SPP"
grep -q 'Time limit exhausted for JobId='"${tjob}_1" "$WORK/slurmctld.log" || fail "slurmctld did not time the part out"
log "fault 2: the part ended $state after $restarts requeue(s), each resuming: $(grep -a 'requeueing' "slurm-${tjob}_1.out" | tr '\n' ' ')"
grep -q -- "$tdir render --resume parts/part1.cstate" "$WORK/calls.log" || fail "the timed-out part was not resumed"
# The merge's dependency: never satisfied once a task ended TIMEOUT (docs/farm.md).
for _ in $(seq 100); do
  reason=$(field "$tmerge" Reason)
  [ "$reason" = Dependency ] || break
  sleep 0.2
done
if [ "$(field "$tmerge" JobState)" = PENDING ]; then
  log "fault 2: the merge job $tmerge waits with reason $reason, as docs/farm.md says; scancel $tmerge and merge-now.sh"
  scancel "$tmerge"
  m=$(bash merge-now.sh)
  wait_completed "$m" 120
else
  wait_completed "$tmerge" 120
  log "fault 2: the merge job $tmerge ran by itself"
fi
cd "$WORK"

# (5) A part cancelled with plain scancel stays cancelled: render.sbatch requeues only a part
# that is still running or timed out.
cdir=$(render_dir cancel path)
cd "$cdir"
out=$(PARTS=1 CPUS=1 SPP=$FAULT_SPP bash submit.sh)
cjob=$(echo "$out" | sed -E 's/parts: job ([0-9]+),.*/\1/')
cmerge=$(echo "$out" | sed -E 's/.*merge: job ([0-9]+)/\1/')
wait_samples parts/part1.cstate 64 300
scancel "${cjob}_1"
wait_done "$cjob" 120
[ "$(field "${cjob}_1" JobState)" = CANCELLED ] || fail "the cancelled part ended $(field "${cjob}_1" JobState)"
[ "$(field "${cjob}_1" Restarts)" = 0 ] || fail "the cancelled part was requeued"
log "cancel: scancel ${cjob}_1: $(field "${cjob}_1" JobState), not requeued: $(grep -a 'cancelled after' "slurm-${cjob}_1.out")"
scancel "$cmerge"
cd "$WORK"

ref=$(render_dir ref-faults path)
res=$(whole_render "$ref" "$FAULT_SPP" "$SLOTS")
read -r w _ _ _ <<<"$res"
log "faults: whole render of $FAULT_SPP spp on $SLOTS threads for the check: $w s"
bitexact "$fdir" "faults (SIGTERM, SIGKILL, missing part)" "$ref"
bitexact "$tdir" "timeout" "$ref"

# ---------------------------------------------------------------------------------------
# 3. GNU parallel over $SLOTS local slots, timed and checked the same way.
for scene in path photon; do
  spp=$PATH_SPP
  [ "$scene" = photon ] && spp=$PHOTON_SPP
  for n in 1 2 4; do
    dir=$(render_dir "parallel-$scene-$n" "$scene")
    cd "$dir"
    t0=$(now)
    N=$n SLOTS=$SLOTS SPP=$spp bash parallel.sh
    wall=$(calc "$(mtime final.exr) - $t0")
    [ "$n" = 1 ] && one=$wall
    log "$scene, GNU parallel, $n part(s) on $SLOTS slots: wall $wall s (speed-up $(calc "${REF_WALL[$scene]} / $wall")x over the whole render, $(calc "$one / $wall")x over 1 part; load $(load))"
    bitexact "$dir" "$scene, GNU parallel, $n part(s)" "$WORK/ref-$scene"
    cd "$WORK"
  done
done
log "load average after: $(cut -d' ' -f1-3 /proc/loadavg)"
log "all checks passed"
