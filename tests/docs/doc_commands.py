#!/usr/bin/env python3
"""Every command that README.md and docs/*.md show, run as printed (tests/docs/README.md).

Finds the commands: every line of a fenced block tagged sh, bash, shell or console; the `$ ` lines
of other fenced blocks; indented code blocks whose first word is a program; inline code spans of
the prose that start like a command (bash, build/, scripts/, cmake, ...) and have an argument.
Then runs them page by page, as a reader who follows the page would: from the repository root,
with the build's programs on PATH, inside a network namespace of the page's own (only a loopback
interface: nothing leaves 127.0.0.0/8, and no other test hears its DDS domain 0) and over an
overlay of the source tree (what a command writes is thrown away with the page). A block is one
shell script; its background commands (`... &`) get Ctrl-C at the end of the block.

Commands are not run, and listed with the reason, when doc_rules.py says so (needs hardware,
root, systemd, a network, more than a minute...) or when they are a synopsis with placeholders
(FILE.mcap, MINUTES, [OPTION]...); doc_rules.py also gives short-duration substitutions and the
commands that run until Ctrl-C. A command that fails, or runs longer than its time, fails the
test, with its file, line, command and output.

Usage: doc_commands.py --source DIR --build DIR [--only FILE]... [--list] [--rules FILE]
                       [--docs FILE]...   (--docs: other pages than README.md and docs/*.md)
"""
import argparse
import dataclasses
import glob
import importlib.util
import os
import re
import shlex
import shutil
import subprocess
import sys
import tempfile
import time

SHELL_TAGS = {"sh", "bash", "shell", "console"}
# Inline code spans that start like this are commands (when they have an argument).
INLINE_START = re.compile(
    r"^(?:[A-Z_][A-Z0-9_]*=\S*\s+)*(?:sudo\s+)?"
    r"(bash|sh|build/|scripts/|\./|cmake|ctest|cpack|flock|apt-get|apt|systemctl|journalctl|"
    r"python3|cyclictest|valgrind|chrt|taskset|ip|Xvfb|DISPLAY=)")
BUILTINS = {"export", "cd", "source", ".", "set", "unset", "wait", "sleep", "echo", "true"}
# A synopsis, not a command: a placeholder word (FILE.mcap, MINUTES, SCENE, DIR), an optional
# [part], an ellipsis, <name>, or a choice a|b outside quotes.
PLACEHOLDER = re.compile(
    r"(?<![\w/=.-])(?:[A-Z][A-Z0-9_]{2,}(?:\.[a-z0-9]+)?|DIR|S|N|G|Y|B)(?![\w=/-])"
    r"|(?<!\S)\[[^\]]*\]|\.\.\.|<[a-z][^>]*>|(?<=\w)\|(?=\w)")


@dataclasses.dataclass
class Command:
    file: str
    line: int
    text: str                # as printed (continuation lines joined)
    block: int               # the unit it belongs to (one block, or one inline span)
    inline: bool = False
    run: str = ""            # what runs (after substitutions)
    skip: str = ""           # why it is not run ("" = it runs)
    auto_skip: bool = False  # not run as a synopsis or a repeat (not by a rule)
    seconds: float = None    # how long it ran
    interrupt: float = 0.0   # Ctrl-C after this many seconds (a command that runs until Ctrl-C)
    timeout: float = 60.0
    setup: list = dataclasses.field(default_factory=list)
    notes: list = dataclasses.field(default_factory=list)

    def where(self):
        return f"{self.file}:{self.line}"


def strip_quotes_and_comment(cmd):
    """The command without quoted strings and its trailing # comment (for the word checks)."""
    s = re.sub(r"'[^']*'|\"[^\"]*\"", "''", cmd)
    return re.sub(r"(^|\s)#.*$", "", s)


def strip_comment_keep_quotes(cmd):
    """The command without its trailing # comment (quotes kept)."""
    out, quote = [], None
    for k, ch in enumerate(cmd):
        if quote:
            if ch == quote:
                quote = None
        elif ch in "'\"":
            quote = ch
        elif ch == "#" and (k == 0 or cmd[k - 1].isspace()):
            break
        out.append(ch)
    return "".join(out).rstrip()


def first_word(cmd):
    words = strip_quotes_and_comment(cmd).split()
    while words and re.match(r"^[A-Za-z_][A-Za-z0-9_]*=", words[0]):
        words = words[1:]
    while words and words[0] in ("sudo", "env", "nice", "flock"):
        if words[0] == "flock" and len(words) > 1:
            words = words[2:]
        else:
            words = words[1:]
    while words and words[0] in ("chrt", "taskset"):
        words = words[3:]
    return words[0] if words else ""


def join_continuations(lines):
    """[(line number, text)] with backslash-continued lines joined into one command."""
    out, cur, start = [], None, 0
    for n, text in lines:
        if cur is None:
            cur, start = text, n
        else:
            cur += "\n" + text
        if not text.rstrip().endswith("\\"):
            out.append((start, cur))
            cur = None
    if cur is not None:
        out.append((start, cur))
    return out


def extract(path, rel):
    """The commands of one Markdown file, in order."""
    lines = open(path, encoding="utf-8").read().split("\n")
    commands, unit = [], 0
    i, in_list, prev_blank = 0, False, True
    while i < len(lines):
        line = lines[i]
        m = re.match(r"^(\s*)(```+|~~~+)\s*([\w+-]*)", line)
        if m:
            fence, tag = m.group(2), m.group(3).lower()
            body, j = [], i + 1
            while j < len(lines) and not lines[j].strip().startswith(fence[:3]):
                body.append((j + 1, lines[j]))
                j += 1
            unit += 1
            if tag in SHELL_TAGS:
                picked = [(n, t.strip()) for n, t in body]
                if tag == "console":
                    picked = [(n, t[2:]) for n, t in picked if t.startswith("$ ")]
            elif tag in ("", "text"):
                picked = [(n, t.strip()[2:]) for n, t in body if t.strip().startswith("$ ")]
            else:
                picked = []
            for n, t in join_continuations(picked):
                if t.strip() and not t.strip().startswith("#"):
                    commands.append(Command(rel, n, t.strip(), unit))
            i, prev_blank = j + 1, False
            continue
        # An indented code block: after a blank line, outside a list.
        if line.startswith("    ") and prev_blank and not in_list and line.strip():
            body, j = [], i
            while j < len(lines) and (lines[j].startswith("    ") or not lines[j].strip()):
                if lines[j].strip():
                    body.append((j + 1, lines[j][4:].rstrip()))
                j += 1
            first = first_word(body[0][1])
            if re.match(r"^[\w./-]+$", first) and (first.startswith(("build/", "scripts/", "kudaku-", "./")) or
                                                   shutil.which(first) or first in BUILTINS):
                unit += 1
                for n, t in join_continuations(body):
                    if not t.strip().startswith("#"):
                        commands.append(Command(rel, n, t.strip(), unit))
            i, prev_blank = j, True
            continue
        stripped = line.strip()
        if re.match(r"^([-*+]|\d+\.)\s", stripped):
            in_list = True
        elif not stripped:
            pass
        elif not line.startswith(" "):
            in_list = in_list and not prev_blank
        if stripped and not line.startswith("    "):
            for span in re.findall(r"`([^`]+)`", line):
                span = span.strip()
                if INLINE_START.match(span) and (len(span.split()) > 1):
                    unit += 1
                    commands.append(Command(rel, i + 1, span, unit, inline=True))
        prev_blank = not stripped
        i += 1
    return commands


def load_rules(path):
    spec = importlib.util.spec_from_file_location("doc_rules", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod.RULES


def apply_rules(commands, rules):
    """Sets run/skip/interrupt/timeout of every command; returns the rules that matched nothing."""
    used = set()
    for c in commands:
        c.run = c.text
        for k, r in enumerate(rules):
            if r.file not in ("*", c.file) or not c.text.startswith(r.command):
                continue
            if r.whole and c.text != r.command:
                continue
            used.add(k)
            if r.skip:
                c.skip = r.skip
            for old, new in r.sub:
                if old not in c.run:
                    c.notes.append(f"substitution {old!r} -> {new!r} matches nothing")
                c.run = c.run.replace(old, new)
            if r.interrupt:
                c.interrupt = r.interrupt
            if r.timeout:
                c.timeout = r.timeout
            if r.setup:
                c.setup = list(r.setup)
        if not c.skip:
            synopsis = PLACEHOLDER.search(strip_quotes_and_comment(c.run))
            if synopsis:
                c.skip = f"a synopsis: '{synopsis.group(0)}' is a placeholder"
                c.auto_skip = True
    # A command run once need not run again on another line (the demo, a server start...):
    # except shell settings and background commands, which the commands after them need.
    seen = {}
    for c in commands:
        if c.skip or c.setup:
            continue
        key = " ".join(strip_comment_keep_quotes(c.run).split())
        if first_word(key) in BUILTINS or is_background(key) or "=" in key.split()[0]:
            continue
        if key in seen:
            c.skip = f"the same command as {seen[key]}, run there"
            c.auto_skip = True
        else:
            seen[key] = c.where()
    return [r for k, r in enumerate(rules) if k not in used]


def is_background(cmd):
    return re.search(r"&\s*$", strip_quotes_and_comment(cmd).rstrip()) is not None


def program_problem(c, source):
    """For a command not run: whether the program it names is missing (it must still exist)."""
    w = first_word(c.text)
    if w.startswith(("build/", "scripts/")) and not os.path.exists(os.path.join(source, w)):
        return f"{w} does not exist"
    return ""


HELPERS = r"""
__fail() { echo "doc-test: FAILED $1: $2" >&3; exit 1; }
# Job control: every command in a process group of its own, with SIGINT as a terminal leaves it
# (a shell's background jobs would ignore it), so Ctrl-C (SIGINT to the group) reaches it all.
set -m
# __run LINE TIMEOUT INTERRUPT COMMAND
__run() {
  local line=$1 timeout=$2 interrupt=$3 cmd=$4 pid rc t=0 limit  # times in tenths of a second
  local start=${EPOCHREALTIME/./}
  trap '__took "$start" "$line"; trap - RETURN' RETURN
  bash -c "$cmd" < /dev/null &
  pid=$!
  limit=$timeout; [ "$interrupt" != 0 ] && limit=$interrupt
  while kill -0 "$pid" 2>/dev/null; do
    if [ "$t" -ge "$limit" ]; then
      kill -INT -- -"$pid" 2>/dev/null
      for _ in $(seq 100); do kill -0 "$pid" 2>/dev/null || break; sleep 0.1; done
      kill -KILL -- -"$pid" 2>/dev/null
      wait "$pid"; rc=$?
      [ "$interrupt" = 0 ] && __fail "$line" "ran longer than $((timeout / 10)) s (stopped; give it a shorter duration or an 'interrupt' in tests/docs/doc_rules.py)"
      [ "$rc" = 0 ] || __fail "$line" "exit code $rc after the Ctrl-C at $((interrupt / 10)) s (0 expected: a program that runs until Ctrl-C ends cleanly on it)"
      return 0
    fi
    sleep 0.1; t=$((t + 1))
  done
  wait "$pid"; rc=$?
  [ "$interrupt" != 0 ] && [ "$rc" != 0 ] && __fail "$line" "exit code $rc (before the Ctrl-C due at $((interrupt / 10)) s)"
  [ "$rc" = 127 ] && __fail "$line" "exit code 127: a program it names is not found"
  [ "$rc" = 0 ] || __fail "$line" "exit code $rc"
}
__took() {  # __took START LINE: how long the command of LINE took
  local us=$(( ${EPOCHREALTIME/./} - $1 )) s
  s="$((us / 1000000)).$(( (us / 100000) % 10 ))"
  echo "    ($s s)"; echo "doc-test: took $2 $s" >&3
}
__bg_pids=(); __bg_lines=()
__bg() {  # __bg LINE COMMAND
  bash -c "$2" < /dev/null &
  __bg_pids+=($!); __bg_lines+=("$1")
}
__end_block() {
  local k rc
  for k in "${!__bg_pids[@]}"; do
    if ! kill -0 "${__bg_pids[$k]}" 2>/dev/null; then
      wait "${__bg_pids[$k]}"; rc=$?
      [ "$rc" = 0 ] || __fail "${__bg_lines[$k]}" "the background command ended early with exit code $rc"
    else
      kill -INT -- -"${__bg_pids[$k]}" 2>/dev/null
    fi
  done
  for k in "${!__bg_pids[@]}"; do
    for _ in $(seq 100); do kill -0 "${__bg_pids[$k]}" 2>/dev/null || break; sleep 0.1; done
    kill -KILL -- -"${__bg_pids[$k]}" 2>/dev/null
    wait "${__bg_pids[$k]}" 2>/dev/null
  done
  __bg_pids=(); __bg_lines=()
}
"""


def page_script(commands, source):
    """The shell script of one page: its blocks in order, each command run by __run or __bg."""
    out = [HELPERS, f"cd {shlex.quote(source)} || {{ echo 'doc-test: FAILED (setup): cannot enter the tree' >&3; exit 1; }}"]
    last_unit = None
    for c in commands:
        if last_unit is not None and c.block != last_unit:
            out.append("__end_block")
        last_unit = c.block
        out.append(f"echo '--- {c.where()}: ' {shlex.quote(c.run)}")
        if c.skip:
            out.append(f"echo {shlex.quote('    (not run: ' + c.skip + ')')}")
            continue
        for k, extra in enumerate(c.setup):
            if is_background(extra):
                out.append(f"__bg {shlex.quote(c.where() + ' (setup ' + str(k + 1) + ')')} "
                           f"{shlex.quote(re.sub(r'&[ ]*$', '', extra.rstrip()))}")
            else:
                out.append(f"{{ {extra} ; }} > /dev/null 2>&1 || true")
        text = c.run
        background = is_background(text)
        if background:
            text = re.sub(r"\s*&\s*(#.*)?$", "", strip_comment_keep_quotes(text)).rstrip()
        word = first_word(text)
        if word in ("export", "cd", "source", ".") or re.match(r"^[A-Za-z_][A-Za-z0-9_]*=\S*$", text):
            out.append(f"{text} || __fail {shlex.quote(c.where())} 'exit code '$?")
        elif background:
            out.append(f"__bg {shlex.quote(c.where())} {shlex.quote(text)}")
        else:
            out.append(f"__run {shlex.quote(c.where())} {int(c.timeout * 10)} {int(c.interrupt * 10)} {shlex.quote(text)}")
    out.append("__end_block")
    out.append("echo 'doc-test: page done' >&3")
    return "\n".join(out) + "\n"


def program_dirs(build):
    dirs = ["server/app", "client_examples/tool", "client_examples/viewer", "client_examples/recorder",
            "client_examples/replay", "client_examples/latency", "client_examples/snapshot",
            "client_examples/bridge", "client_examples/foxglove", "tools", "bench", "bench/bullet",
            "tests/clients"]
    return [os.path.join(build, d) for d in dirs if os.path.isdir(os.path.join(build, d))]


def run_page(rel, commands, source, build, keep):
    """Runs one page's commands in a network, mount and PID namespace of its own over an overlay
    of the source tree. Returns (ok, message, output, seconds)."""
    work = tempfile.mkdtemp(prefix="kudaku-doc-")
    script = os.path.join(work, "page.sh")
    with open(script, "w") as f:
        f.write(page_script(commands, source))
    upper, workdir = os.path.join(work, "upper"), os.path.join(work, "work")
    os.makedirs(upper)
    os.makedirs(workdir)
    build_mount = ""
    if os.path.realpath(build) != os.path.realpath(os.path.join(source, "build")):
        # A build elsewhere appears as build/ of the tree, over an overlay of its own.
        bu, bw = os.path.join(work, "build-upper"), os.path.join(work, "build-work")
        os.makedirs(bu)
        os.makedirs(bw)
        build_mount = (f"mkdir -p {shlex.quote(source)}/build && mount -t overlay overlay -o "
                       f"lowerdir={shlex.quote(build)},upperdir={shlex.quote(bu)},workdir={shlex.quote(bw)} "
                       f"{shlex.quote(source)}/build && ")
    # /tmp, /opt and /etc/opt of the page's own (an install into /opt/kudaku goes there).
    scratch_mounts = "mount -t tmpfs tmpfs /opt && mkdir -p /etc/opt && mount -t tmpfs tmpfs /etc/opt && "
    if not any(p == "/tmp" or p.startswith("/tmp/") for p in (os.path.realpath(source), os.path.realpath(build))):
        scratch_mounts = "mount -t tmpfs tmpfs /tmp && " + scratch_mounts

    env = dict(os.environ)
    env["PATH"] = ":".join(program_dirs(build) + [env.get("PATH", "/usr/bin:/bin")])
    env.pop("CYCLONEDDS_URI", None)
    env["KUDAKU_BUILD_DIR"] = os.path.join(source, "build")
    env["TERM"] = "dumb"
    inner = (f"mount -t overlay overlay -o lowerdir={shlex.quote(source)},upperdir={shlex.quote(upper)},"
             f"workdir={shlex.quote(workdir)} {shlex.quote(source)} && {build_mount}"
             f"exec 4< {shlex.quote(script)} && {scratch_mounts}"
             f"ip link set lo up && exec bash /dev/fd/4")
    log = os.path.join(work, "output.txt")
    t0 = time.monotonic()
    with open(log, "w") as out:
        # fd 3 carries the verdict lines, apart from the commands' own output.
        r_fd, w_fd = os.pipe()
        p = subprocess.Popen(["unshare", "--mount", "--net", "--pid", "--fork", "--kill-child",
                              "bash", "-c", "exec 3>&" + str(w_fd) + "; " + inner],
                             stdout=out, stderr=subprocess.STDOUT, env=env, pass_fds=(w_fd,),
                             cwd="/")
        os.close(w_fd)
        verdict = b""
        with os.fdopen(r_fd, "rb") as r:
            verdict = r.read()
        p.wait()
    seconds = time.monotonic() - t0
    output = open(log, errors="replace").read()
    if not keep:
        shutil.rmtree(work, ignore_errors=True)
    v = verdict.decode(errors="replace")
    for where, secs in re.findall(r"doc-test: took (\S+) ([0-9.]+)", v):
        for c in commands:
            if c.where() == where and not c.skip and c.seconds is None:
                c.seconds = float(secs)
                break
    if "doc-test: FAILED" in v:
        return False, v.strip().split("\n")[-1], output, seconds
    if "doc-test: page done" not in v:
        return False, f"doc-test: FAILED {rel}: the page's script ended early (exit code {p.returncode})", output, seconds
    return True, "", output, seconds


def one_line(text):
    return re.sub(r"\s*\\\n\s*", " ", text)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--source", required=True)
    ap.add_argument("--build", required=True)
    ap.add_argument("--rules", default=os.path.join(os.path.dirname(os.path.abspath(__file__)), "doc_rules.py"))
    ap.add_argument("--docs", action="append", default=[], help="pages to read instead of README.md and docs/*.md")
    ap.add_argument("--only", action="append", default=[], help="run only these pages (e.g. docs/recording.md)")
    ap.add_argument("--except", dest="skip_pages", action="append", default=[],
                    help="run every page but these (ctest runs README.md and docs/recording.md as tests of their own)")
    ap.add_argument("--list", action="store_true", help="list the commands and what would happen; run nothing")
    ap.add_argument("--keep", action="store_true", help="keep the scratch directories")
    a = ap.parse_args()
    source, build = os.path.abspath(a.source), os.path.abspath(a.build)
    pages = a.docs or (["README.md"] + sorted(os.path.relpath(p, source) for p in glob.glob(os.path.join(source, "docs", "*.md"))))
    for rel in a.only + a.skip_pages:
        if rel not in pages:
            print(f"doc-test: --only/--except {rel}: not a page (pages: {', '.join(pages)})", file=sys.stderr)
            return 2
    commands = []
    for rel in pages:
        commands += extract(os.path.join(source, rel), rel)
    stale = apply_rules(commands, load_rules(a.rules))

    # The pages this run owns (all, or --only's, less --except's): it runs, lists and judges
    # theirs; the others are read only for what repeats across pages.
    def mine(rel):
        return (not a.only or rel in a.only) and rel not in a.skip_pages

    commands = [c for c in commands if mine(c.file)]
    failures = []
    for r in stale:
        if not mine(r.file):
            continue
        failures.append(f"tests/docs/doc_rules.py: the rule ({r.file!r}, {r.command!r}) matches no command any more: "
                        "update it to the command as the page prints it now, or remove it")
    for c in commands:
        for n in c.notes:
            failures.append(f"{c.where()}: {c.text!r}: {n}")
        # A synopsis or a repeat is not run, but the program it names must still exist.
        if c.skip and c.auto_skip:
            p = program_problem(c, source)
            if p:
                failures.append(f"{c.where()}: {c.text!r} (not run: {c.skip}): {p}")
    run = [c for c in commands if not c.skip]
    skipped = [c for c in commands if c.skip]
    if a.list:
        for c in commands:
            print(f"{c.where()}: {'RUN ' if not c.skip else 'SKIP'} {c.run if not c.skip else c.text}"
                  + (f"   [not run: {c.skip}]" if c.skip else "")
                  + (f"   [Ctrl-C after {c.interrupt:g} s]" if c.interrupt else ""))
        return 0
    if os.geteuid() != 0:
        print("doc-test: needs root (a network namespace and an overlay per page, so the pages' commands "
              "can neither reach the network nor change the tree); not run", file=sys.stderr)
        return 77
    total = time.monotonic()
    by_page = {}
    for c in commands:
        by_page.setdefault(c.file, []).append(c)
    times = []
    for rel, cs in by_page.items():
        if all(c.skip for c in cs):
            continue
        ok, msg, output, seconds = run_page(rel, cs, source, build, a.keep)
        times.append((rel, seconds))
        print(f"doc-test: {rel}: {sum(1 for c in cs if not c.skip)} commands run in {seconds:.1f} s: "
              f"{'ok' if ok else 'FAILED'}", flush=True)
        if not ok:
            m = re.match(r"doc-test: FAILED (\S+): (.*)", msg)
            where, why = (m.group(1), m.group(2)) if m else (rel, msg)
            cmd = next((c.text for c in cs if c.where() == where and not c.skip), "")
            failures.append(f"{where}: {cmd!r}: {why}\n--- the page's output (last 60 lines):\n" +
                            "\n".join(output.rstrip().split("\n")[-60:]))
    summary = (f"doc-test: {sum(s for _, s in times):.0f} s running the pages "
               f"({', '.join(f'{p} {s:.0f} s' for p, s in times)}); {time.monotonic() - total:.0f} s in all")
    if failures:
        # Only what failed, so a CI log's tail shows it (the lists: --list).
        sys.stdout.flush()
        print(f"\n{len(failures)} documented command(s) do not run as printed:", file=sys.stderr)
        for f in failures:
            print("  " + f, file=sys.stderr)
        print("(a command that cannot run here: a rule in tests/docs/doc_rules.py, tests/docs/README.md)", file=sys.stderr)
        print(summary, file=sys.stderr)
        return 1
    print()
    print(f"Commands run ({len(run)}):")
    for c in run:
        extra = []
        if c.run != c.text:
            extra.append(f"run as: {c.run}")
        if c.interrupt:
            extra.append(f"Ctrl-C after {c.interrupt:g} s")
        if c.seconds is not None:
            extra.append(f"{c.seconds:.1f} s")
        print(f"  {c.where()}: {one_line(c.text)}" + (f"   [{'; '.join(one_line(e) for e in extra)}]" if extra else ""))
    print(f"Commands not run ({len(skipped)}), with the reason:")
    for c in skipped:
        print(f"  {c.where()}: {one_line(c.text)}   [{c.skip}]")
    print(summary)
    return 0


if __name__ == "__main__":
    sys.exit(main())
