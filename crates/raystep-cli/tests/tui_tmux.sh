#!/usr/bin/env bash
# End-to-end test of the terminal stepper: the real binary in a real terminal (tmux).
#
#   tests/tui_tmux.sh target/release/raystep
#
# Builds nothing. Starts `raystep step` in a detached 100x30 tmux session on a private tmux
# server (never the user's), moves the cursor, traces, steps, opens the help, toggles an option
# and mouse capture, exports, resizes the window below the minimum and back, quits with q, and
# checks the exit status and that the terminal was restored (normal screen, no mouse reporting,
# cursor shown, cooked mode). Further runs resize before any key and quit with Ctrl-C, end by
# SIGTERM (within a second, while idle), SIGHUP and SIGQUIT, raise the depth of an exploding tree
# until it is refused, and kill a tmux server under a stepper and check that the stepper ends
# with it (none is left running). Exits non-zero with a message on any failure.
set -u

if [ $# -ne 1 ] || [ ! -x "$1" ]; then
    echo "usage: $0 PATH/TO/raystep (an executable binary)" >&2
    exit 2
fi
BIN=$(cd "$(dirname "$1")" && pwd)/$(basename "$1")
SCENES=$(cd "$(dirname "$0")/../../../scenes/tests" && pwd)
if ! command -v tmux >/dev/null; then
    echo "tui_tmux: FAIL: tmux is not installed (apt-get install tmux)" >&2
    exit 2
fi

WORK=$(mktemp -d "${TMPDIR:-/tmp}/raystep-tmux.XXXXXX")
SOCKET0="raystep-e2e-$$"
SOCKET=$SOCKET0
tm() { tmux -L "$SOCKET" -f /dev/null "$@"; }
# Steppers this script started that must be gone by its end (see `ended_within`).
WATCH=""
cleanup() {
    tmux -L "$SOCKET0" -f /dev/null kill-server >/dev/null 2>&1
    tmux -L "$SOCKET0-gone" -f /dev/null kill-server >/dev/null 2>&1
    for p in $WATCH; do kill -KILL "$p" 2>/dev/null; done
    rm -rf "$WORK"
}
trap cleanup EXIT

SESSION=e2e
pane() { tm capture-pane -p -t "$SESSION" 2>/dev/null; }
fail() {
    echo "tui_tmux: FAIL: $*" >&2
    echo "--- pane ($SESSION):" >&2
    pane >&2
    echo "---" >&2
    exit 1
}
# wait_for TEXT [SECONDS]: until the pane shows TEXT (fixed string).
wait_for() {
    local tries=$(( ${2:-10} * 10 ))
    for _ in $(seq 1 "$tries"); do
        pane | grep -qF -- "$1" && return 0
        sleep 0.1
    done
    fail "timed out waiting for '$1'"
}
# wait_gone TEXT: until the pane no longer shows TEXT.
wait_gone() {
    for _ in $(seq 1 100); do
        pane | grep -qF -- "$1" || return 0
        sleep 0.1
    done
    fail "'$1' is still on screen"
}
flag() { tm display-message -p -t "$SESSION" "#{$1}"; }
expect_flag() {
    local got
    for _ in $(seq 1 30); do
        got=$(flag "$1")
        [ "$got" = "$2" ] && return 0
        sleep 0.1
    done
    fail "tmux #{$1} is '$got', expected '$2' ($3)"
}
# The cursor's pixel from the status bar: prints "X Y".
cursor() { pane | sed -n 's/.*pixel \([0-9]*\),\([0-9]*\) (course.*/\1 \2/p' | head -n 1; }

# start SESSION [ENV] [ARGS]: runs the stepper (with the environment assignments ENV and the
# arguments ARGS, both optional) through a wrapper that records its exit status and the tty mode
# after it returns, then keeps the pane open so the screen can be inspected.
start() {
    SESSION=$1
    # `\\\$?`: tmux runs the command through sh, whose double quotes would otherwise expand `$?`
    # to its own status (0) before bash ever runs the stepper.
    local cmd="cd '$WORK' && env ${2:-} '$BIN' step ${3:-}; echo \\\$? > '$WORK/$1.rc'; stty -a > '$WORK/$1.stty'; echo RAYSTEP-EXITED; exec sleep 600"
    tm new-session -d -s "$1" -x 100 -y 30 "bash --norc --noprofile -c \"$cmd\"" || fail "cannot start tmux"
    wait_for "Preview"
    wait_for " rays " 30 # the first preview render finished (its cost is shown)
}
# finished SESSION [STATUS]: the process exited with STATUS (default 0) and left the terminal
# as it found it.
finished() {
    wait_for RAYSTEP-EXITED
    local rc
    rc=$(cat "$WORK/$1.rc" 2>/dev/null) || fail "no exit status recorded"
    [ "$rc" = "${2:-0}" ] || fail "raystep step exited with status $rc, expected ${2:-0}"
    expect_flag alternate_on 0 "the alternate screen was left"
    expect_flag mouse_any_flag 0 "mouse reporting is off again"
    expect_flag mouse_button_flag 0 "mouse reporting is off again"
    expect_flag cursor_flag 1 "the cursor is shown again"
    grep -qE '(^| )icanon( |$)' "$WORK/$1.stty" || fail "the tty is still in raw mode (no icanon): $(cat "$WORK/$1.stty")"
    grep -qE '(^| )echo( |$)' "$WORK/$1.stty" || fail "the tty does not echo after exit"
    pane | grep -qF "Ray tree" && fail "the stepper's screen is still shown after exit"
    return 0
}

# stepper_pid: the pid of the stepper running in the current session's pane.
stepper_pid() {
    local pane_pid pid
    pane_pid=$(flag pane_pid)
    for _ in $(seq 1 30); do
        pid=$(pgrep -P "$pane_pid" -x raystep | head -n 1)
        [ -n "$pid" ] && { echo "$pid"; return 0; }
        sleep 0.1
    done
    fail "cannot find the stepper's process"
}
# ended_within PID SECONDS WHAT: the process PID is gone (or a zombie) within SECONDS, else it is
# killed and the test fails.
ended_within() {
    local tries=$(( $2 * 20 )) state
    for _ in $(seq 1 "$tries"); do
        state=$(ps -o stat= -p "$1" 2>/dev/null) || return 0
        case "$state" in Z*) return 0 ;; esac
        sleep 0.05
    done
    ps -o pid,ppid,stat,time,args -p "$1" >&2
    kill -KILL "$1" 2>/dev/null
    fail "the stepper (pid $1) is still running $2 s after $3"
}

# --- run 1: move, trace, step, help, toggles, mouse, export, resize, q ---------------------------
start e2e
expect_flag alternate_on 1 "the stepper uses the alternate screen"
expect_flag mouse_any_flag 1 "the stepper enables mouse capture"

read -r X0 Y0 <<<"$(cursor)"
[ -n "${X0:-}" ] || fail "no 'pixel X,Y' in the status bar"
tm send-keys -t e2e Right l j
X=$((X0 + 2)) Y=$((Y0 + 1))
wait_for "pixel $X,$Y (course"
tm send-keys -t e2e L Left
X=$((X + 9))
wait_for "pixel $X,$Y (course"

tm send-keys -t e2e Enter
wait_for "Ray tree of $X,$Y"
pane | grep -qE '▶ +0 primary' || fail "step 1 is not the primary ray"
tm send-keys -t e2e n
for _ in $(seq 1 50); do pane | grep -qE '▶ +0\.L1 shadow' && break; sleep 0.1; done
pane | grep -qE '▶ +0\.L1 shadow' || fail "n did not step to the shadow ray 0.L1"
wait_for "Node 0.L1"
tm send-keys -t e2e p
for _ in $(seq 1 50); do pane | grep -qE '▶ +0 primary' && break; sleep 0.1; done
pane | grep -qE '▶ +0 primary' || fail "p did not step back to the primary ray"

tm send-keys -t e2e '?'
wait_for "Esc or ? closes this help"
wait_for "export tree .txt + .png"
tm send-keys -t e2e Escape
wait_gone "Esc or ? closes this help"

tm send-keys -t e2e s
for _ in $(seq 1 50); do pane | grep -qE 'shadows off|s- r\+' && break; sleep 0.1; done
pane | grep -qE 'shadows off|s- r\+' || fail "s did not turn shadows off in the status bar"
pane | grep -qE '▶ +0\.L' && fail "shadows off but the tree still has shadow rays selected"
wait_for " rays " 30
tm send-keys -t e2e s

tm send-keys -t e2e m
expect_flag mouse_any_flag 0 "m turns mouse capture off"
wait_for "mouse capture off"
tm send-keys -t e2e m
expect_flag mouse_any_flag 1 "m turns mouse capture on again"

tm send-keys -t e2e e
wait_for "wrote raystep-" 30
ls "$WORK"/raystep-*-"$X"-"$Y".txt >/dev/null 2>&1 || fail "no exported tree text in the working directory"
ls "$WORK"/raystep-*-"$X"-"$Y".png >/dev/null 2>&1 || fail "no exported PNG in the working directory"
head -n 1 "$WORK"/raystep-*-"$X"-"$Y".txt | grep -qx "raytree v1" || fail "the exported text is not a raytree v1 dump"

tm resize-window -t e2e -x 50 -y 12
wait_for "terminal too small"
wait_for "need at least 60x16"
tm resize-window -t e2e -x 100 -y 30
wait_for "Preview"
wait_for "Ray tree of $X,$Y"
wait_for "pixel $X,$Y (course"

tm send-keys -t e2e q
finished e2e

# --- run 2: a resize before any key is seen; Ctrl-C quits cleanly too ------------------------------
start e2e-ctrlc
tm resize-window -t e2e-ctrlc -x 50 -y 12
wait_for "terminal too small"
tm send-keys -t e2e-ctrlc C-c
finished e2e-ctrlc

# --- run 3: an explicit --color wins over NO_COLOR (crossterm alone would drop every colour) ------
start e2e-nocolor "NO_COLOR=1" "--color 256"
tm capture-pane -p -e -t e2e-nocolor | grep -q $'\e\[38;5;[0-9]*m▀' ||
    fail "NO_COLOR=1 --color 256: the preview has no 256-colour cells"
tm send-keys -t e2e-nocolor q
finished e2e-nocolor

# --- run 4: --color 16 writes the ANSI colour codes (crossterm alone writes 38;5;N, which a
# terminal of 16 colours does not understand) -----------------------------------------------------
start e2e-16 "" "--color 16"
CELLS=$(tm capture-pane -p -e -t e2e-16)
grep -q $'\e\[3[0-7]m\|\e\[9[0-7]m' <<<"$CELLS" || fail "--color 16: no ANSI foreground codes on screen"
grep -q $'\e\[[34]8;5;' <<<"$CELLS" && fail "--color 16: 256-colour selections on screen"
tm send-keys -t e2e-16 q
finished e2e-16

# --- runs 5-7: SIGTERM, SIGHUP and SIGQUIT restore the terminal (cursor included), then end by
# the signal (status 128 + N); SIGTERM while the stepper waits for a key ends it within a second --
for sig in TERM:143 HUP:129 QUIT:131; do
    start "e2e-${sig%%:*}"
    PID=$(stepper_pid)
    WATCH="$WATCH $PID"
    sleep 0.5 # idle: waiting for input
    kill -"${sig%%:*}" "$PID"
    ended_within "$PID" 1 "SIG${sig%%:*}"
    finished "e2e-${sig%%:*}" "${sig##*:}"
done

# --- run 8: an exploding tree is refused with what to lower; q works at once -------------------
start e2e-bomb "" "'$SCENES/exploding_tree.ray' -w 40 -r 12 --pixel 20,15"
wait_for "Ray tree of 20,15"
PID=$(stepper_pid)
WATCH="$WATCH $PID"
# Up to depth 40 (28 presses): from depth 21 the tree has more than 20,000 rays.
for _ in $(seq 1 28); do tm send-keys -t e2e-bomb +; done
wait_for "at depth 40): lower the depth with -" 20
wait_for "Over 20000 rays at depth 40"
tm send-keys -t e2e-bomb q
ended_within "$PID" 2 "q with an exploding tree and an endless preview"
finished e2e-bomb

# --- run 9: a stepper whose terminal goes away (tmux killed, an SSH connection dropped) ends ------
SOCKET="$SOCKET0-gone"
start e2e-gone
PID=$(stepper_pid)
WATCH="$WATCH $PID"
tm kill-server
ended_within "$PID" 1 "its tmux server was killed"

echo "tui_tmux: ok (move, trace, step, help, toggle, mouse, export, resize, q, Ctrl-C, --color over NO_COLOR, --color 16, SIGTERM, SIGHUP, SIGQUIT, exploding tree, terminal gone)"
