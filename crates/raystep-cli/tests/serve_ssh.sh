#!/usr/bin/env bash
# End-to-end test of `raystep serve` with the real OpenSSH client (`ssh -tt` in tmux).
#
#   crates/raystep-cli/tests/serve_ssh.sh target/release/raystep
#
# Builds nothing. Makes throwaway keys, starts the server on 127.0.0.1 and a port it picks
# itself, and checks: the host key is made 0600 and readable by ssh-keygen; an unknown key is
# refused; the stepper is drawn at 80x24; Enter traces; a resize to 120x40 redraws wide; 20
# sessions at once all draw; the server burns no CPU while they idle nor after they all leave;
# SIGTERM ends the server within seconds, telling the connected student. Only loopback
# addresses; every wait is bounded. Exits non-zero with a message on any failure.
set -u

if [ $# -ne 1 ] || [ ! -x "$1" ]; then
    echo "usage: $0 PATH/TO/raystep (an executable binary)" >&2
    exit 2
fi
BIN=$(cd "$(dirname "$1")" && pwd)/$(basename "$1")
for tool in tmux ssh ssh-keygen; do
    command -v $tool >/dev/null || { echo "serve_ssh: FAIL: $tool is not installed" >&2; exit 2; }
done

WORK=$(mktemp -d "${TMPDIR:-/tmp}/raystep-serve.XXXXXX")
SOCKET="raystep-serve-e2e-$$"
tm() { tmux -L "$SOCKET" -f /dev/null "$@"; }
SRV=""
cleanup() {
    tm kill-server >/dev/null 2>&1
    [ -n "$SRV" ] && kill -KILL "$SRV" 2>/dev/null
    rm -rf "$WORK"
}
trap cleanup EXIT

fail() {
    echo "serve_ssh: FAIL: $*" >&2
    echo "--- server log:" >&2
    cat "$WORK/log" >&2
    echo "---" >&2
    exit 1
}
pane() { tm capture-pane -p -t "$1" 2>/dev/null; }
# wait_pane TARGET TEXT [SECONDS]: until the pane shows TEXT (fixed string).
wait_pane() {
    local tries=$(( ${3:-15} * 10 ))
    for _ in $(seq 1 "$tries"); do
        pane "$1" | grep -qF -- "$2" && return 0
        sleep 0.1
    done
    echo "--- pane $1:" >&2
    pane "$1" >&2
    fail "timed out waiting for '$2' in $1"
}
# wait_log TEXT [SECONDS]: until the server's log has a line with TEXT.
wait_log() {
    local tries=$(( ${2:-15} * 10 ))
    for _ in $(seq 1 "$tries"); do
        grep -qF -- "$1" "$WORK/log" && return 0
        sleep 0.1
    done
    fail "timed out waiting for '$1' in the server's log"
}
# cpu_ticks PID: user + system time so far, in clock ticks (fields 14 and 15 of /proc/PID/stat).
cpu_ticks() { awk '{print $14 + $15}' "/proc/$1/stat"; }
# idle_check WHAT SECONDS: the server used at most 0.2 s of CPU over SECONDS.
idle_check() {
    local before after hz
    hz=$(getconf CLK_TCK)
    before=$(cpu_ticks "$SRV")
    sleep "$2"
    after=$(cpu_ticks "$SRV")
    echo "serve_ssh: CPU $1: $(( after - before )) ticks ($hz a second) over $2 s"
    [ $(( (after - before) * 5 )) -le "$hz" ] || fail "the server burnt CPU $1: $(( after - before )) ticks in $2 s"
}

ssh-keygen -q -t ed25519 -N '' -C student -f "$WORK/student" || fail "ssh-keygen"
ssh-keygen -q -t ed25519 -N '' -C stranger -f "$WORK/stranger" || fail "ssh-keygen"
cp "$WORK/student.pub" "$WORK/authorized_keys"

"$BIN" serve --listen 127.0.0.1:0 --host-key "$WORK/host_key" \
    --authorized-keys "$WORK/authorized_keys" --max-per-ip 30 2>"$WORK/log" &
SRV=$!
wait_log "listening on 127.0.0.1:"
PORT=$(sed -n 's/.*listening on 127\.0\.0\.1:\([0-9]*\).*/\1/p' "$WORK/log" | head -1)
[ -n "$PORT" ] || fail "no port in the log"

mode=$(stat -c %a "$WORK/host_key")
[ "$mode" = 600 ] || fail "host key mode $mode, not 600"
ssh-keygen -y -f "$WORK/host_key" >/dev/null || fail "ssh-keygen cannot read the host key"

SSH="ssh -tt -p $PORT -o StrictHostKeyChecking=no -o UserKnownHostsFile=/dev/null -o LogLevel=ERROR -o IdentitiesOnly=yes -o BatchMode=yes -o ConnectTimeout=10"

# An unknown key: ssh gives up, the server logs the refusal.
timeout 20 $SSH -i "$WORK/stranger" stranger@127.0.0.1 </dev/null >/dev/null 2>&1 \
    && fail "an unknown key got in"
wait_log "refused stranger@127.0.0.1"

tm new-session -d -s main -x 80 -y 24 "$SSH -i $WORK/student alice@127.0.0.1"
tm set-option -t main remain-on-exit on >/dev/null
wait_pane main "? help"
wait_pane main "Preview"
last=$(pane main | sed -n 24p)
first=$(pane main | sed -n 1p)
case "$last" in "? help"*) ;; *) fail "80x24: the hint bar is not on row 24: '$last'" ;; esac
[ "$(printf %s "$first" | wc -m)" -eq 80 ] || fail "80x24: the top row is not 80 wide: '$first'"
wait_log "connect alice@127.0.0.1"

tm send-keys -t main Enter
wait_pane main "Ray tree of"

tm resize-window -t main -x 120 -y 40
wait_pane main "Diagram"
last=$(pane main | sed -n 40p)
case "$last" in "? help"*) ;; *) fail "120x40: the hint bar is not on row 40: '$last'" ;; esac
top=$(pane main | sed -n 1p)
[ "$(printf %s "$top" | wc -m)" -eq 120 ] || fail "120x40: the top row is not 120 wide: '$top'"

for i in $(seq 1 20); do
    tm new-window -d -t main -n "s$i" "$SSH -i $WORK/student s$i@127.0.0.1"
done
for i in $(seq 1 20); do
    wait_pane "main:s$i" "? help" 30
done
wait_log "21 sessions"
echo "serve_ssh: 21 sessions drawn"

idle_check "with 21 idle sessions" 10

# Everyone leaves but the first: their sessions end at once.
for i in $(seq 1 20); do
    tm kill-window -t "main:s$i"
done
wait_log "disconnect s20@" 10
for _ in $(seq 1 100); do
    [ "$(grep -c 'disconnect s' "$WORK/log")" -ge 20 ] && break
    sleep 0.1
done
[ "$(grep -c 'disconnect s' "$WORK/log")" -ge 20 ] || fail "not every session ended"
grep -q ", 1 sessions$" <(tail -1 "$WORK/log") || fail "the count is not back to 1: $(tail -1 "$WORK/log")"
idle_check "after 20 left" 5

# SIGTERM: the student is told, the server ends.
kill -TERM "$SRV"
for _ in $(seq 1 50); do
    kill -0 "$SRV" 2>/dev/null || break
    sleep 0.1
done
kill -0 "$SRV" 2>/dev/null && fail "the server did not end within 5 s of SIGTERM"
wait "$SRV"
status=$?
SRV=""
[ "$status" = 0 ] || fail "the server ended with status $status after SIGTERM"
wait_pane main "the server is shutting down"
grep -q "disconnect alice@127.0.0.1.*(server shutdown), 0 sessions" "$WORK/log" || fail "no shutdown line in the log"

echo "serve_ssh: OK (80x24, Enter, 120x40, 21 sessions, idle CPU, SIGTERM)"
