#!/usr/bin/env python3
"""Hostile-user probe of cellspread's run and output code: nothing a user computed is lost.

    python3 tools/hostile_probe.py --exe PATH [--only SUBSTRING] [--jobs N] [--keep] [--list]

What it holds cellspread to: no case loses or corrupts data, crashes, hangs, grows memory
without bound, or exits 1. Case names start with the number of the class of accident they try
(c01_ ... c17_, listed at each class's heading below; x_ for the others).

Every case runs in its own folder under /tmp (removed afterwards unless --keep), each child under
a hard timeout (a hang is a failure) and an address-space limit (ulimit -v, 8 GiB: a memory
blow-up is a failure, not a crashed machine). Checks made on EVERY case besides its own:
  * exit code never 1, no death by a signal the case did not send (never 139);
  * a refusal (exit 2) or an I/O failure (exit 3 or 5) prints exactly one line on stderr, without
    raw control characters; exit 4 / 130 / 143 at most one line;
  * no stack trace (Python traceback, C++ terminate, sanitizer report, HDF5-DIAG) in any output;
  * files that existed before the case's action are byte-identical after it, unless the case
    expects them to change;
  * every results.h5 / checkpoint.h5 left is readable by h5py, /series/time finite and increasing;
  * no process left whose command line or working folder lies inside the case's folder;
  * no child's peak resident memory above 3 GiB.
The expectations are the FIXED behaviour: exit 2 for refusals, 3 or 5 for an I/O failure, and
where both are sound either a refusal or success is accepted.

Standard library + h5py + numpy (Debian's /usr/bin/python3). Needs root for the cases that drop
to user nobody (read-only folders) and mount a small tmpfs in a private mount namespace (disk
full); without root those cases report a failure saying so.
"""

import argparse
import concurrent.futures
import fnmatch
import hashlib
import json
import os
import random
import re
import shutil
import signal
import stat
import subprocess
import sys
import tempfile
import threading
import time
import traceback
from pathlib import Path

# Our own h5py reads must not be refused by HDF5's file locks (a child may be running); the
# children get the environment the probe was started with.
_ORIGINAL_LOCKING = os.environ.get("HDF5_USE_FILE_LOCKING")
os.environ["HDF5_USE_FILE_LOCKING"] = "FALSE"

import h5py  # noqa: E402
import numpy as np  # noqa: E402

SOURCE = Path(__file__).resolve().parent.parent
STUDIES = SOURCE / "studies"
AS_LIMIT_KIB = 8 * 1024 * 1024          # ulimit -v of every child
RSS_LIMIT_KIB = 3 * 1024 * 1024         # peak resident memory counted as a blow-up
NOBODY = 65534
IO_CODES = {3, 5}                        # the distinct exit code of an I/O failure (either, until told)
QUICK = 10.0                             # "refused quickly": seconds
STACK_PATTERNS = [
    (re.compile(r"Traceback \(most recent call last\)"), "Python traceback"),
    (re.compile(r"terminate called"), "C++ terminate"),
    (re.compile(r"HDF5-DIAG"), "HDF5 error stack"),
    (re.compile(r"AddressSanitizer|LeakSanitizer|UndefinedBehaviorSanitizer|runtime error:"), "sanitizer report"),
    (re.compile(r"(?m)^\s*#\d+\s+0x[0-9a-fA-F]+"), "stack trace"),
    (re.compile(r"Segmentation fault|core dumped|Aborted"), "crash report"),
    (re.compile(r"internal error"), "internal error"),
]
SIGNAL_EXIT_CODES = {128 + s: s for s in (4, 5, 6, 7, 8, 9, 11, 24, 25, 31)}  # a shell's report of a death
HDF5_SIGNATURE = b"\x89HDF\r\n\x1a\n"      # the first 8 bytes of an HDF5 file


class CaseAbort(Exception):
    pass


class FixtureError(Exception):
    pass


# ----------------------------------------------------------------------------------------------
# small helpers


def sets(*assignments):
    out = []
    for assignment in assignments:
        out += ["--set", assignment]
    return out


SHORT_SETS = ["time.t_end=2e-8", "output.checkpoint_every_steps=5"]
LONG_SETS = ["time.t_end=1.2e-6", "mesh.cell_core_cells=6", "mesh.cell_shell_layers=3",
             "mesh.substrate_core_cells=6", "mesh.substrate_ring_layers=3", "mesh.substrate_layers=2",
             "output.checkpoint_every_steps=50"]
LONG_T_END = 1.2e-6


def short_study(*extra):
    """A 2D shear drop of 2e-8 s (a fraction of a second)."""
    return [str(STUDIES / "demo_shear_drop2d.toml"), "-q", *sets(*SHORT_SETS, *extra)]


def long_study(*extra):
    """The small 2D droplet with every term (0.4-2 s), checkpoints every 50 steps."""
    return [str(STUDIES / "droplet2d.toml"), "-q", *sets(*LONG_SETS, *extra)]


def first_line(text):
    for line in text.splitlines():
        if line.strip():
            return line.strip()
    return ""


def short(text, n=150):
    text = text.replace("\n", "\\n")
    return text if len(text) <= n else text[: n - 3] + "..."


def sha256(path):
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def tree_state(root):
    """{relative path: (kind, digest)} of everything under root (symlinks not followed)."""
    state = {}
    root = Path(root)
    if not root.exists():
        return state
    for dirpath, dirnames, filenames in os.walk(root):
        for name in dirnames + filenames:
            p = Path(dirpath) / name
            rel = str(p.relative_to(root))
            try:
                st = os.lstat(p)
            except OSError:
                continue
            if stat.S_ISLNK(st.st_mode):
                state[rel] = ("link", os.readlink(p))
            elif stat.S_ISDIR(st.st_mode):
                state[rel] = ("dir", None)
            elif stat.S_ISREG(st.st_mode):
                try:
                    state[rel] = ("file", sha256(p))
                except OSError as e:
                    state[rel] = ("file", "unreadable: %s" % e)
            else:
                state[rel] = ("special", None)
    return state


def status_of(path):
    try:
        with h5py.File(path, "r") as f:
            value = f["/provenance"].attrs.get("status")
            if isinstance(value, bytes):
                value = value.decode(errors="replace")
            return None if value is None else str(value)
    except Exception:
        return None


def h5_problem(path):
    """None if h5py reads every dataset and attribute and /series/time is finite and increasing."""
    try:
        with h5py.File(path, "r") as f:
            def visit(name, obj):
                for key in obj.attrs:
                    obj.attrs[key]
                if isinstance(obj, h5py.Dataset):
                    obj[()]
            for key in f.attrs:
                f.attrs[key]
            f.visititems(visit)
            if "series/time" in f:
                t = np.asarray(f["series/time"][()], dtype=float)
                if not np.all(np.isfinite(t)):
                    return "non-finite value in /series/time"
                if t.size > 1 and not np.all(np.diff(t) > 0):
                    return "/series/time not increasing"
    except Exception as e:  # noqa: BLE001
        return "unreadable by h5py (%s: %s)" % (type(e).__name__, short(str(e), 100))
    return None


def h5_content(path):
    """Every dataset's bytes and every attribute outside /provenance, for a bitwise comparison."""
    content = {}
    with h5py.File(path, "r") as f:
        def attrs_of(name, obj):
            if name == "provenance" or name.startswith("provenance/"):
                return
            for key in obj.attrs:
                value = obj.attrs[key]
                content["@%s:%s" % (name, key)] = np.asarray(value).tobytes() if isinstance(value, np.ndarray) \
                    else repr(value)
        attrs_of("", f)

        def visit(name, obj):
            attrs_of(name, obj)
            if isinstance(obj, h5py.Dataset):
                data = obj[()]
                if obj.dtype.kind == "O":
                    content[name] = repr(data)
                else:
                    content[name] = (str(obj.dtype), obj.shape, np.asarray(data).tobytes())
        f.visititems(visit)
    return content


def compare_results(reference, other):
    """The first difference between two results files (datasets, attributes outside /provenance)."""
    try:
        a = h5_content(reference)
        b = h5_content(other)
    except Exception as e:  # noqa: BLE001
        return "cannot read (%s)" % short(str(e), 100)
    for key in sorted(set(a) | set(b)):
        if key not in b:
            return "%s missing" % key
        if key not in a:
            return "%s extra" % key
        if a[key] != b[key]:
            return "%s differs" % key
    return None


def procs_under(root):
    """Processes whose command line or working folder lies inside root (not zombies)."""
    root_s = str(root)
    root_b = root_s.encode()
    found = []
    me = os.getpid()
    for entry in os.listdir("/proc"):
        if not entry.isdigit() or int(entry) == me:
            continue
        try:
            with open("/proc/%s/stat" % entry, "rb") as f:
                state = f.read().rsplit(b")", 1)[1].split()[0]
            if state in (b"Z", b"X"):
                continue
            with open("/proc/%s/cmdline" % entry, "rb") as f:
                cmd = f.read()
        except OSError:
            continue
        try:
            cwd = os.readlink("/proc/%s/cwd" % entry)
        except OSError:
            cwd = ""
        if root_b in cmd or cwd == root_s or cwd.startswith(root_s + "/"):
            found.append((int(entry), cmd.replace(b"\0", b" ").decode(errors="replace").strip()))
    return found


def wait_checkpoints(proc, folder, count, timeout=60.0):
    """Until `proc` has replaced folder/checkpoint.h5 `count` times (0: until the folder holds
    anything). A moment tied to the run's progress, not to the machine's speed. False if the
    process ended first."""
    folder = Path(folder)
    end = time.monotonic() + timeout
    seen, last = 0, None
    while time.monotonic() < end:
        if proc.poll() is not None:
            return False
        if count == 0:
            try:
                if any(folder.iterdir()):
                    return True
            except OSError:
                pass
        else:
            try:
                st = os.stat(folder / "checkpoint.h5")
                key = (st.st_ino, st.st_mtime_ns, st.st_size)
            except OSError:
                key = None
            if key is not None and key != last:
                last = key
                seen += 1
                if seen >= count:
                    return True
        time.sleep(0.0002)
    return False


# ----------------------------------------------------------------------------------------------
# child processes


class Result:
    def __init__(self, label, argv):
        self.label = label
        self.argv = argv
        self.code = None
        self.sig = None
        self.out = ""
        self.err = ""
        self.elapsed = 0.0
        self.maxrss = 0
        self.hung = False
        self.timeout = None
        self.allowed_signals = set()
        self.pid = None
        self.checks = True  # generic checks on this result
        self.flagged = False  # its exit was already reported by the case

    def brief(self):
        if self.hung:
            what = "hung (killed after %.0f s)" % (self.timeout or 0)
        elif self.sig is not None:
            what = "killed by signal %d" % self.sig
        else:
            what = "exit %s" % self.code
        line = first_line(self.err) or first_line(self.out)
        return what + (' "%s"' % short(line, 140) if line else "")


class Proc:
    def __init__(self, owner, args, label, cwd, fsize=None, ignore_xfsz=False, as_nobody=False,
                 redirect="", raw_argv=None, stdin_path=None, env_extra=None):
        self.owner = owner
        n = owner.next_index()
        safe = re.sub(r"[^A-Za-z0-9_.-]", "_", label)[:40]
        self.out_path = owner.io / ("%02d-%s.out" % (n, safe))
        self.err_path = owner.io / ("%02d-%s.err" % (n, safe))
        probe = owner.probe
        exe = probe.exe_nobody if as_nobody else probe.exe
        self.exe_real = os.path.realpath(exe)
        args = [str(a) for a in args]
        if raw_argv is None:
            prefix = "ulimit -c 0; ulimit -v %d; " % AS_LIMIT_KIB
            if fsize is not None:
                prefix += "ulimit -f %d; " % max(1, fsize // 512)  # dash: 512-byte blocks
            if ignore_xfsz:
                prefix += "trap '' XFSZ; "
            if as_nobody:
                runner = 'exec setpriv --reuid=%d --regid=%d --clear-groups "$0" "$@"' % (NOBODY, NOBODY)
            else:
                runner = 'exec "$0" "$@"'
            argv = ["/bin/sh", "-c", prefix + runner + (" " + redirect if redirect else ""), exe] + args
        else:
            argv = [str(a) for a in raw_argv]
        self.result = Result(label, [exe] + args)
        env = dict(probe.env)
        env.update(env_extra or {})
        stdin = open(stdin_path, "rb") if stdin_path else subprocess.DEVNULL
        with open(self.out_path, "wb") as fo, open(self.err_path, "wb") as fe:
            self.popen = subprocess.Popen(argv, cwd=str(cwd), env=env, stdin=stdin, stdout=fo, stderr=fe,
                                          start_new_session=True, close_fds=True)
        if stdin_path:
            stdin.close()
        self.pid = self.popen.pid
        self.result.pid = self.pid
        self.start = time.monotonic()
        self.done = False
        owner.results.append(self.result)

    def _finish(self, status, usage):
        self.done = True
        self.popen.returncode = os.waitstatus_to_exitcode(status)
        r = self.result
        r.elapsed = time.monotonic() - self.start
        r.maxrss = usage.ru_maxrss
        if os.WIFSIGNALED(status):
            r.sig = os.WTERMSIG(status)
        else:
            r.code = os.WEXITSTATUS(status)
        r.out = self.out_path.read_bytes().decode(errors="replace")
        r.err = self.err_path.read_bytes().decode(errors="replace")

    def poll(self):
        if self.done:
            return self.result
        try:
            pid, status, usage = os.wait4(self.pid, os.WNOHANG)
        except ChildProcessError:
            self.done = True
            return self.result
        if pid == 0:
            return None
        self._finish(status, usage)
        return self.result

    def alive(self):
        return self.poll() is None

    def wait(self, timeout=60.0):
        timeout = self.owner.clip(timeout)
        end = time.monotonic() + timeout
        delay = 0.002
        while True:
            if self.poll() is not None:
                return self.result
            if time.monotonic() > end:
                break
            time.sleep(delay)
            delay = min(delay * 1.5, 0.05)
        self.result.hung = True
        self.result.timeout = timeout
        try:
            os.killpg(self.pid, signal.SIGKILL)
        except OSError:
            pass
        _, status, usage = os.wait4(self.pid, 0)
        self._finish(status, usage)
        return self.result

    def wait_exec(self, timeout=10.0):
        """Until the shell wrapper has exec'd the program (signals then reach the program)."""
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            if self.poll() is not None:
                return False
            try:
                if os.readlink("/proc/%d/exe" % self.pid) == self.exe_real:
                    return True
            except OSError:
                pass
            time.sleep(0.0005)
        return False

    def send(self, sig):
        if sig == signal.SIGKILL:
            self.result.allowed_signals.add(sig)
        if self.poll() is None:
            try:
                os.kill(self.pid, sig)
            except OSError:
                pass

    def send_group(self, sig):
        if sig == signal.SIGKILL:
            self.result.allowed_signals.add(sig)
        try:
            os.killpg(self.pid, sig)
        except OSError:
            pass


class Owner:
    """What Proc needs: probe, io folder, results list, an index and the deadline."""

    def __init__(self, probe, io):
        self.probe = probe
        self.io = Path(io)
        self.io.mkdir(parents=True, exist_ok=True)
        self.results = []
        self._n = 0
        self.deadline = None

    def next_index(self):
        self._n += 1
        return self._n

    def clip(self, t):
        if self.deadline is None:
            return t
        return max(0.5, min(t, self.deadline - time.monotonic()))


# ----------------------------------------------------------------------------------------------
# fixtures: runs made once and copied into the cases that need them


class Fixtures:
    def __init__(self, probe):
        self.probe = probe
        self.root = probe.root / "_fixtures"
        self.lock = threading.RLock()
        self.made = {}

    def get(self, name):
        with self.lock:
            if name not in self.made:
                try:
                    self.made[name] = ("ok", getattr(self, "make_" + name)())
                except FixtureError as e:
                    self.made[name] = ("error", str(e))
                except Exception as e:  # noqa: BLE001
                    self.made[name] = ("error", "%s: %s" % (type(e).__name__, e))
            kind, value = self.made[name]
        if kind == "error":
            raise FixtureError("%s: %s" % (name, value))
        return value

    def _owner(self, name):
        folder = self.root / name
        if folder.exists():
            shutil.rmtree(folder)
        folder.mkdir(parents=True)
        return Owner(self.probe, folder / "io"), folder

    def _run_complete(self, name, study):
        owner, folder = self._owner(name)
        run = folder / "run"
        r = Proc(owner, ["run", *study, "--out", run], name, cwd=folder).wait(120)
        if r.code != 0 or status_of(run / "results.h5") != "complete":
            raise FixtureError("the run did not complete: %s" % r.brief())
        return run, r

    def _interrupt(self, name, study, checkpoints=1):
        """A run stopped by SIGTERM once it has written `checkpoints` checkpoints."""
        owner, folder = self._owner(name)
        run = folder / "run"
        p = Proc(owner, ["run", *study, "--out", run], name, cwd=folder)
        wait_checkpoints(p, run, checkpoints)
        p.send(signal.SIGTERM)
        r = p.wait(60)
        status = status_of(run / "results.h5") or ""
        if r.code != 143 or not (run / "checkpoint.h5").is_file() or not status.startswith("interrupted"):
            raise FixtureError("expected exit 143 with a checkpoint and status 'interrupted': %s, status %r"
                               % (r.brief(), status))
        return run

    def make_short_complete(self):
        return self._run_complete("short_complete", short_study())[0]

    def make_long_ref(self):
        run, r = self._run_complete("long_ref", long_study())
        self.probe.long_seconds = max(0.2, r.elapsed)
        return run

    def make_long_interrupted(self):
        self.get("long_ref")
        return self._interrupt("long_interrupted", long_study())

    def make_long_interrupted_late(self):
        self.get("long_ref")
        return self._interrupt("long_interrupted_late", long_study(), checkpoints=15)

    def make_long_visc_interrupted(self):
        return self._interrupt("long_visc_interrupted", long_study("cell.viscosity=0.02"))

    def make_long_visc_ref(self):
        return self._run_complete("long_visc_ref", long_study("cell.viscosity=0.02"))[0]

    def make_shear_interrupted(self):
        return self._interrupt("shear_interrupted",
                               [str(STUDIES / "demo_shear_drop2d.toml"), "-q",
                                *sets("output.checkpoint_every_steps=5")])

    def make_long_failed(self):
        owner, folder = self._owner("long_failed")
        run = folder / "run"
        r = Proc(owner, ["run", *long_study("time.t_end=6e-6"), "--out", run], "long_failed", cwd=folder).wait(120)
        if r.code != 4:
            raise FixtureError("expected the coarse droplet to fail (exit 4) at 1.8 us: %s" % r.brief())
        return run

    def make_race_calibration(self):
        """t_end of a shear drop that runs about 5 s here (the run the races are against)."""
        owner, folder = self._owner("race_calibration")
        t = 2e-7
        r = Proc(owner, ["run", str(STUDIES / "demo_shear_drop2d.toml"), "-q",
                         *sets("time.t_end=%g" % t, "output.checkpoint_every_steps=50"), "--out", folder / "run"],
                 "calibrate", cwd=folder).wait(120)
        if r.code != 0:
            raise FixtureError("calibration run failed: %s" % r.brief())
        seconds = max(r.elapsed, 0.05)
        race = min(max(t * 5.0 / seconds, 4e-7), 1e-5)
        self.probe.race_seconds = seconds * race / t
        return float("%.3g" % race)

    def make_race_interrupted(self):
        race = self.get("race_calibration")
        study = [str(STUDIES / "demo_shear_drop2d.toml"), "-q",
                 *sets("time.t_end=%g" % race, "output.checkpoint_every_steps=50")]
        return self._interrupt("race_interrupted", study)


# ----------------------------------------------------------------------------------------------
# cases


class Case:
    def __init__(self, cls, name, fn, timeout):
        self.cls = cls
        self.name = ("c%02d_" % cls if cls else "x_") + name
        self.fn = fn
        self.timeout = timeout


CASES = []


def case(cls, name, timeout=60):
    def register(fn):
        CASES.append(Case(cls, name, fn, timeout))
        return fn
    return register


def cases(cls, fn, rows, timeout=60):
    """One case a row, registered in the rows' order: the row (name, *args) runs fn(ctx, *args)."""
    for name, *args in rows:
        case(cls, name, timeout)(lambda ctx, args=tuple(args): fn(ctx, *args))


class Ctx(Owner):
    def __init__(self, probe, the_case):
        self.root = probe.root / the_case.name
        self.root.mkdir(parents=True)
        os.chmod(self.root, 0o755)
        super().__init__(probe, self.root / "io")
        self.case = the_case
        self.work = self.root / "work"
        self.work.mkdir()
        os.chmod(self.work, 0o755)
        self.failures = []
        self.details = []
        self.protected = None
        self.may_change = []
        self.broken = set()
        self.deadline = time.monotonic() + the_case.timeout

    # -- running
    def spawn(self, args, label="run", cwd=None, **kw):
        return Proc(self, args, label, cwd=cwd or self.work, **kw)

    def run(self, args, label="run", timeout=60.0, **kw):
        return self.spawn(args, label, **kw).wait(timeout)

    # -- outcomes
    def fail(self, message):
        self.failures.append(message)

    def abort(self, message):
        self.fail(message)
        raise CaseAbort()

    def note(self, message):
        self.details.append(message)

    def expect(self, r, codes, what=None):
        codes = set(codes)
        if r.hung or r.sig is not None or r.code not in codes:
            r.flagged = True
            self.fail("%s: expected exit %s, got %s" % (what or r.label, "/".join(str(c) for c in sorted(codes)),
                                                      r.brief()))
            return False
        return True

    def expect_quick(self, r, seconds=QUICK, what=None):
        if not r.hung and r.elapsed > seconds:
            self.fail("%s: took %.1f s (more than %.0f s)" % (what or r.label, r.elapsed, seconds))

    def flag_understood(self, r, flag):
        if flag in r.err and re.search(r"not expected|unrecognized|unknown option|[Ee]xtras", r.err):
            self.fail("%s not understood: %s" % (flag, r.brief()))
            return False
        return True

    def message(self, r):
        """r's stderr with the case's folder taken out (its name must not satisfy a needle)."""
        return r.err.replace(str(self.root), "<case>")

    def require_option(self, command, option):
        """Fails the case when `cellspread COMMAND --help` does not offer OPTION (a refusal of an
        unknown option would otherwise pass for the expected refusal)."""
        if not self.probe.offers(command, option):
            self.fail("%s %s is not offered by this build (cellspread %s --help)" % (command, option, command))
            return False
        return True

    def names_pid(self, r, pids, what):
        pids = [p for p in pids if p]
        if not any(re.search(r"(?<!\d)%d(?!\d)" % p, self.message(r)) for p in pids):
            self.fail("%s: refusal does not name the holder's pid %s: %s" % (what, pids[0] if pids else "?", r.brief()))

    # -- fixtures and files
    def fixture(self, name):
        try:
            return self.probe.fixtures.get(name)
        except FixtureError as e:
            self.abort("fixture %s" % e)

    def copy_fixture(self, name, dest="run"):
        src = self.fixture(name)
        target = self.work / dest
        shutil.copytree(src, target, symlinks=True)
        return target

    def race_study(self, *extra, factor=1.0):
        t = self.fixture("race_calibration") * factor
        return [str(STUDIES / "demo_shear_drop2d.toml"), "-q",
                *sets("time.t_end=%.3g" % t, "output.checkpoint_every_steps=50", *extra)]

    def protect(self):
        self.protected = tree_state(self.work)

    def corrupt(self, path, data):
        """Writes the bytes `data` as the file `path`, which the generic checks then leave unread."""
        Path(path).write_bytes(data)
        self.broken.add(str(path))

    def expect_resume_refused(self, folder, timeout=60.0):
        """With the case's files protected, `run --resume folder` must be refused (exit 2)."""
        self.protect()
        return self.expect(self.run(["run", "--resume", folder], "resume", timeout=timeout), {2})

    def allow_change(self, *patterns):
        self.may_change.extend(patterns)

    def unchanged_failures(self):
        if self.protected is None:
            return []
        now = tree_state(self.work)
        problems = []
        for rel, before in sorted(self.protected.items()):
            if any(fnmatch.fnmatch(rel, p) for p in self.may_change):
                continue
            after = now.get(rel)
            if after is None:
                problems.append("%s deleted" % rel)
            elif after != before:
                problems.append("%s changed" % rel if before[0] == after[0] else "%s replaced by a %s" % (rel, after[0]))
        return problems

    def check_unchanged(self, what="after the refusal"):
        problems = self.unchanged_failures()
        if problems:
            self.fail("%s: %s" % (what, ", ".join(problems[:4]) + (" ..." if len(problems) > 4 else "")))
        self.protected = None
        return not problems

    def check_complete(self, folder, what="the run"):
        path = Path(folder) / "results.h5"
        if not path.is_file():
            self.fail("%s: no results.h5 in %s" % (what, Path(folder).name))
            return False
        problem = h5_problem(path)
        if problem:
            self.fail("%s: results.h5 %s" % (what, problem))
            return False
        status = status_of(path)
        if status != "complete":
            self.fail("%s: results.h5 status %r, expected 'complete'" % (what, status))
            return False
        return True

    def check_same_as(self, folder, fixture, what="the resumed run"):
        difference = compare_results(self.fixture(fixture) / "results.h5", Path(folder) / "results.h5")
        if difference:
            self.fail("%s: results.h5 not bitwise the uninterrupted run's (%s)" % (what, difference))
            return False
        return True

    def resume_to_reference(self, folder, fixture="long_ref", what="resume"):
        """--resume must finish the run bitwise as the uninterrupted one."""
        r = self.run(["run", "--resume", folder], what, timeout=60)
        if self.expect(r, {0}, what) and self.check_complete(folder, what):
            self.check_same_as(folder, fixture, what)
        return r

    def wait_for_entries(self, proc, folder, settle=0.2, timeout=20.0):
        """Until `folder` holds something while `proc` runs, then `settle` seconds more."""
        end = time.monotonic() + timeout
        while time.monotonic() < end and proc.alive():
            try:
                if any(Path(folder).iterdir()):
                    break
            except OSError:
                pass
            time.sleep(0.005)
        time.sleep(settle)
        return proc.alive()


# ---- generic checks ----------------------------------------------------------------------------


def generic_checks(ctx):
    failures = []
    # processes left behind (a grace period for ones that are just ending)
    end = time.monotonic() + 5.0
    left = procs_under(ctx.root)
    while left and time.monotonic() < end:
        time.sleep(0.1)
        left = procs_under(ctx.root)
    if left:
        failures.append("process left running: " + "; ".join("pid %d %s" % (pid, short(cmd, 100)) for pid, cmd in left[:3]))
        for pid, _ in left:
            try:
                os.kill(pid, signal.SIGKILL)
            except OSError:
                pass
    for r in ctx.results:
        if not r.checks:
            continue
        if r.hung:
            if not r.flagged:
                failures.append("%s: hang, no exit within %.0f s" % (r.label, r.timeout or 0))
            continue
        if r.sig is not None and r.sig not in r.allowed_signals and not r.flagged:
            failures.append("%s: killed by signal %d (%s)" % (r.label, r.sig, signal.Signals(r.sig).name))
        if r.code == 1 and not r.flagged:
            failures.append("%s: exit 1 %s" % (r.label, r.brief()))
        if r.code in SIGNAL_EXIT_CODES and not r.flagged:
            failures.append("%s: exit %d (death by %s)" % (r.label, r.code, signal.Signals(SIGNAL_EXIT_CODES[r.code]).name))
        for pattern, what in STACK_PATTERNS:
            if r.flagged and what == "internal error":
                continue
            if pattern.search(r.err) or pattern.search(r.out):
                failures.append("%s: %s in its output" % (r.label, what))
                break
        if r.maxrss > RSS_LIMIT_KIB:
            failures.append("%s: peak memory %.1f GiB" % (r.label, r.maxrss / 1048576))
        if r.code is not None and r.code != 0:
            lines = [line for line in r.err.split("\n")]
            if lines and lines[-1] == "":
                lines.pop()
            if r.code in {2} | IO_CODES:
                if len(lines) != 1 or not lines[0].strip():
                    failures.append("%s: exit %d with %d lines on stderr, expected exactly one%s"
                                    % (r.label, r.code, len(lines), (": " + short(r.err, 120)) if r.err else ""))
            elif len(lines) > 1:
                failures.append("%s: exit %d with %d lines on stderr, expected at most one: %s"
                                % (r.label, r.code, len(lines), short(r.err, 120)))
            if r.code in {2, 4, 130, 143} | IO_CODES and lines:
                if any((ord(c) < 32 and c != "\t") or ord(c) == 127 for c in "".join(lines)):
                    failures.append("%s: raw control character in its message: %r" % (r.label, short(r.err, 100)))
    failures += ["files before the action: " + p for p in ctx.unchanged_failures()[:4]]
    for dirpath, _, filenames in os.walk(ctx.work):
        for name in filenames:
            if not (name == "results.h5" or name == "checkpoint.h5"):
                continue
            path = Path(dirpath) / name
            if str(path) in ctx.broken or path.is_symlink() or not path.is_file():
                continue
            problem = h5_problem(path)
            if problem:
                failures.append("%s: %s" % (path.relative_to(ctx.work), problem))
    return failures


# ---- what the cases do to files and folders ----------------------------------------------------


def _truncated_to_half(ctx, path):
    data = path.read_bytes()
    ctx.corrupt(path, data[: len(data) // 2])


def _made_a_folder(ctx, path):
    path.unlink()
    path.mkdir()


def _made_a_link_to_dev_zero(ctx, path):
    path.unlink()
    path.symlink_to("/dev/zero")


def _read_only_folder(ctx):
    """work/ro, root's (0755): not writable by user nobody."""
    ro = ctx.work / "ro"
    ro.mkdir()
    os.chmod(ro, 0o755)
    return ro


# ================================================================================================
# (1) two processes in one output folder


def _race(ctx, second_args, first="run", second_label="second"):
    """Starts the first process, then the second while it runs: second exit 2 naming the pid,
    the first finishes complete."""
    run = ctx.work / "run"
    if first == "run":
        p = ctx.spawn(["run", *ctx.race_study(), "--out", run], "first")
        ctx.wait_for_entries(p, run)
    else:  # a resume of an interrupted race run
        run = ctx.copy_fixture("race_interrupted")
        p = ctx.spawn(["run", "--resume", run], "first resume")
        p.wait_exec()
        time.sleep(0.4)
    if not p.alive():
        ctx.abort("the first process ended before the second started (%s)" % p.result.brief())
    rs = []
    for i, args in enumerate(second_args):
        rs.append(ctx.spawn(args(run), "%s%d" % (second_label, i + 1)))
    results = [q.wait(30) for q in rs]
    still = p.alive()
    holders = [p.pid] + [pid for pid, _ in procs_under(ctx.root) if pid not in {q.pid for q in rs}]
    for r in results:
        if ctx.expect(r, {2}, r.label):
            ctx.names_pid(r, holders, r.label)
    r1 = p.wait(90)
    if not still and r1.code == 0:
        ctx.fail("inconclusive: the first process had ended when the second was answered")
    if ctx.expect(r1, {0}, "first process"):
        ctx.check_complete(run, "first process")
    return run, r1, results


@case(1, "second_run_out_while_first_runs", timeout=120)
def _(ctx):
    _race(ctx, [lambda run: ["run", *ctx.race_study(), "--out", run]])


@case(1, "second_resume_while_first_runs", timeout=120)
def _(ctx):
    _race(ctx, [lambda run: ["run", "--resume", run]])


@case(1, "second_run_other_study_while_first_runs", timeout=120)
def _(ctx):
    _race(ctx, [lambda run: ["run", *long_study(), "--out", run]])


@case(1, "second_run_through_symlink_alias", timeout=120)
def _(ctx):
    (ctx.work / "alias").symlink_to("run")
    _race(ctx, [lambda run: ["run", *ctx.race_study(), "--out", ctx.work / "alias"]])


@case(1, "second_run_through_dotdot_path", timeout=120)
def _(ctx):
    (ctx.work / "sub").mkdir()
    _race(ctx, [lambda run: ["run", *ctx.race_study(), "--out", str(ctx.work / "sub") + "/../run/."]])


@case(1, "second_run_relative_path_from_other_cwd", timeout=120)
def _(ctx):
    _race(ctx, [lambda run: ["run", *ctx.race_study(), "--out", "run/"]])


@case(1, "second_run_with_overwrite_while_first_runs", timeout=120)
def _(ctx):
    run, r1, results = _race(ctx, [lambda run: ["run", *ctx.race_study(), "--out", run, "--overwrite"]])
    ctx.flag_understood(results[0], "--overwrite")


@case(1, "first_resume_second_resume", timeout=120)
def _(ctx):
    _race(ctx, [lambda run: ["run", "--resume", run]], first="resume")


@case(1, "first_resume_second_run_out", timeout=120)
def _(ctx):
    _race(ctx, [lambda run: ["run", *ctx.race_study(), "--out", run]], first="resume")


@case(1, "three_processes_at_once", timeout=120)
def _(ctx):
    _race(ctx, [lambda run: ["run", "--resume", run], lambda run: ["run", *ctx.race_study(), "--out", run]])


@case(1, "params_on_results_while_running", timeout=120)
def _(ctx):
    run = ctx.work / "run"
    p = ctx.spawn(["run", *ctx.race_study(), "--out", run], "first")
    ctx.wait_for_entries(p, run, settle=0.5)
    target = run / "results.h5"
    if target.exists():
        r = ctx.run(["params", target], "params while running", timeout=20)
        ctx.expect(r, {0, 2}, "params while the run writes")
    r1 = p.wait(90)
    if ctx.expect(r1, {0}, "first process"):
        ctx.check_complete(run, "first process")


@case(1, "second_sweep_in_one_folder", timeout=150)
def _(ctx):
    study = write_sweep(ctx, [("a", []), ("b", [])], base="shear", t_end=ctx.fixture("race_calibration"))
    out = ctx.work / "out"
    p = ctx.spawn(["run", study, "-j", "2", "--out", out, "-q"], "first sweep")
    ctx.wait_for_entries(p, out, settle=0.6)
    if not p.alive():
        ctx.abort("the first sweep ended early (%s)" % p.result.brief())
    r = ctx.run(["run", study, "-j", "2", "--out", out, "-q"], "second sweep", timeout=60)
    holders = [p.pid] + [pid for pid, _ in procs_under(ctx.root)]
    if ctx.expect(r, {2}, "second sweep"):
        ctx.names_pid(r, holders, "second sweep")
    r1 = p.wait(120)
    if ctx.expect(r1, {0}, "first sweep"):
        _check_cases_complete(ctx, out)


# ================================================================================================
# (2) a run refused after set-up leaves an existing folder (an interrupted run's checkpoint) as it was


def _refused_into(ctx, fixture, study, what):
    run = ctx.copy_fixture(fixture)
    ctx.protect()
    r = ctx.run(["run", *study, "--out", run], what, timeout=QUICK + 5)
    ctx.expect(r, {2}, what)
    ctx.expect_quick(r, what=what)
    return run


# (name, the folder's fixture, the study of the refused run, what it is)
cases(2, _refused_into, [
    ("dt_above_critical_into_interrupted_folder", "long_interrupted", long_study("time.dt=1"), "run with time.dt=1"),
    ("dt_just_above_critical_into_interrupted_folder", "long_interrupted", long_study("time.dt=3e-9"),
     "run with time.dt=3e-9"),
    ("degenerate_radius_into_interrupted_folder", "long_interrupted", long_study("cell.radius=1e-300"),
     "run with cell.radius=1e-300"),
])
cases(2, _refused_into, [
    ("huge_mesh_into_interrupted_folder", "long_interrupted", long_study("mesh.dim=3", "mesh.cell_core_cells=200"),
     "run with a 3D 200^3 mesh"),
    ("unreachable_snapshots_into_interrupted_folder", "long_interrupted",
     long_study("output.snapshot_interval=1.2e-18"), "run with 1e12 snapshots"),
], timeout=40)
cases(2, _refused_into, [
    ("other_study_refused_into_interrupted_folder", "long_interrupted", short_study("time.dt=1"),
     "shear-drop run with time.dt=1"),
    ("refused_into_complete_folder", "long_ref", long_study("time.dt=1"), "run with time.dt=1"),
])


@case(2, "refused_then_resume_still_bitwise")
def _(ctx):
    run = _refused_into(ctx, "long_interrupted", long_study("time.dt=1"), "run with time.dt=1")
    ctx.check_unchanged()
    ctx.resume_to_reference(run)


@case(2, "refused_with_set_error_into_interrupted_folder")
def _(ctx):
    _refused_into(ctx, "long_interrupted", long_study("cell.viscosity=-1"), "run with cell.viscosity=-1")


# ================================================================================================
# (3) a complete results.h5 is not replaced by a rerun killed early, nor reused without --overwrite


cases(3, _refused_into, [
    ("rerun_same_study_into_complete_folder_refused", "long_ref", long_study(), "rerun without --overwrite"),
    ("rerun_other_study_into_complete_folder_refused", "long_ref", short_study(), "other study without --overwrite"),
    ("rerun_initial_state_only_into_complete_folder_refused", "long_ref", long_study("time.t_end=0"),
     "time.t_end=0 run without --overwrite"),
])


@case(3, "rerun_into_complete_folder_sigkill_at_start")
def _(ctx):
    run = ctx.copy_fixture("long_ref")
    ctx.protect()
    p = ctx.spawn(["run", *ctx.race_study(), "--out", run], "rerun")
    p.wait_exec()
    time.sleep(0.03)
    p.send(signal.SIGKILL)
    r = p.wait(30)
    if r.sig is None:
        ctx.expect(r, {2}, "rerun without --overwrite")


def _overwrite_killed(ctx, sig, delay):
    ctx.require_option("run", "--overwrite")
    run = ctx.copy_fixture("short_complete")
    ctx.protect()
    ctx.allow_change("run/checkpoint.h5", "run/.*", "run/*.tmp*", "run/*lock*")
    # A run of several seconds (the shear drop to 20 us, about 66,000 steps): the signal must find
    # it going.
    p = ctx.spawn(["run", *short_study("time.t_end=2e-5"), "--out", run, "--overwrite"], "rerun --overwrite")
    p.wait_exec()
    time.sleep(delay)
    alive = p.alive()
    p.send(sig)
    r = p.wait(30)
    if not alive:
        ctx.flag_understood(r, "--overwrite")
        ctx.fail("the --overwrite run ended before the signal: %s" % r.brief())
    elif sig == signal.SIGTERM:
        ctx.expect(r, {143}, "the --overwrite run stopped by SIGTERM")
    elif sig == signal.SIGINT:
        ctx.expect(r, {130}, "the --overwrite run stopped by SIGINT")
    # the complete results of the earlier run must still be there, byte for byte
    problems = [p_ for p_ in ctx.unchanged_failures() if p_.startswith("run/results.h5")]
    if problems:
        ctx.fail("the complete results.h5 was replaced by a run stopped early (%s)" % ", ".join(problems))
    ctx.protected = None


# (name, the signal, its delay after exec in s)
cases(3, _overwrite_killed, [
    ("overwrite_sigkill_during_setup", signal.SIGKILL, 0.02),
    ("overwrite_sigkill_mid_run", signal.SIGKILL, 1.0),
    ("overwrite_sigterm_mid_run", signal.SIGTERM, 1.0),
    ("overwrite_sigint_mid_run", signal.SIGINT, 0.6),
])


@case(3, "overwrite_refused_dt_leaves_complete_folder")
def _(ctx):
    run = ctx.copy_fixture("long_ref")
    ctx.protect()
    r = ctx.run(["run", *long_study("time.dt=1"), "--out", run, "--overwrite"], "--overwrite with time.dt=1")
    ctx.expect(r, {2})
    ctx.flag_understood(r, "--overwrite")


@case(3, "overwrite_completes_bitwise_and_keeps_other_files")
def _(ctx):
    run = ctx.copy_fixture("short_complete")
    (run / "notes.txt").write_text("the user's own notes\n")
    ctx.protect()
    ctx.allow_change("run/results.h5", "run/checkpoint.h5", "run/results.xdmf")
    r = ctx.run(["run", *long_study(), "--out", run, "--overwrite"], "run --overwrite")
    ctx.flag_understood(r, "--overwrite")
    if ctx.expect(r, {0}) and ctx.check_complete(run):
        ctx.check_same_as(run, "long_ref", "the --overwrite run")
        r2 = ctx.run(["run", "--resume", run], "resume of the complete run")
        ctx.expect(r2, {0})


def _fresh_run_into(ctx, fixture, what):
    """A fresh run of the long study (no --overwrite) into a copy of `fixture`'s folder: refused
    (exit 2) with the folder's files left as they were, or complete and bitwise the uninterrupted
    run."""
    run = ctx.copy_fixture(fixture)
    ctx.protect()
    r = ctx.run(["run", *long_study(), "--out", run], what)
    if ctx.expect(r, {0, 2}) and r.code == 0:
        ctx.protected = None
        ctx.check_complete(run)
        ctx.check_same_as(run, "long_ref", "the new run")


@case(3, "rerun_into_failed_folder")
def _(ctx):
    _fresh_run_into(ctx, "long_failed", "run into a failed run's folder")


# ================================================================================================
# (4) disk full and file-size limits


def _after_io_failure(ctx, run, r, what):
    """Exit 3/5, the last checkpoint intact (it resumes to the uninterrupted result), status not
    left 'running' unless the message says there was no room to mark it ("failed:
    output: <why>" where it can still be written)."""
    if r.code == 0:
        ctx.fail("%s: the limit was never reached (exit 0); the probe's limit is too large" % what)
        return
    ctx.expect(r, IO_CODES, what)
    results = run / "results.h5"
    if results.is_file() and h5_problem(results) is None:
        status = status_of(results)
        if status == "running" and "no room to mark it" not in r.err:
            ctx.fail("%s: results.h5 status left 'running'" % what)
    checkpoint = run / "checkpoint.h5"
    if checkpoint.is_file():
        problem = h5_problem(checkpoint)
        if problem:
            ctx.fail("%s: checkpoint.h5 %s" % (what, problem))
            ctx.broken.add(str(checkpoint))
            return
        ctx.resume_to_reference(run, what="resume without the limit")


def _fsize_case(ctx, fraction_of, fraction, ignore_xfsz, start="fresh"):
    ref = ctx.fixture("long_ref")
    sizes = {"results": (ref / "results.h5").stat().st_size, "checkpoint": (ref / "checkpoint.h5").stat().st_size,
             "bytes": 1}
    limit = int(sizes[fraction_of] * fraction)
    if start == "fresh":
        run = ctx.work / "run"
        args = ["run", *long_study(), "--out", run]
    else:
        run = ctx.copy_fixture("long_interrupted")
        limit = (run / "results.h5").stat().st_size + int(fraction)
        args = ["run", "--resume", run]
    r = ctx.run(args, "run under ulimit -f %d bytes%s" % (limit, ", SIGXFSZ ignored" if ignore_xfsz else ""),
                timeout=60, fsize=limit, ignore_xfsz=ignore_xfsz)
    _after_io_failure(ctx, run, r, "file-size limit %d bytes" % limit)


# (name, the reference file the limit is a fraction of ("bytes": none), the fraction, SIGXFSZ
# ignored, the run: fresh or a resume)
cases(4, _fsize_case, [
    ("fsize_2k_at_creation", "bytes", 2048, False),
    ("fsize_2k_at_creation_sigxfsz_ignored", "bytes", 2048, True),
    ("fsize_below_checkpoint_size", "checkpoint", 0.5, False),
    ("fsize_just_above_checkpoint_size_sigxfsz_ignored", "checkpoint", 1.3, True),
    ("fsize_mid_run", "results", 0.6, False),
    ("fsize_mid_run_sigxfsz_ignored", "results", 0.6, True),
    ("fsize_near_the_end_sigxfsz_ignored", "results", 0.95, True),
    ("fsize_during_resume", "bytes", 20000, False, "resume"),
    ("fsize_during_resume_sigxfsz_ignored", "bytes", 20000, True, "resume"),
])


def _disk_full(ctx, kib, start="fresh"):
    if os.geteuid() != 0:
        ctx.abort("needs root (a tmpfs in a private mount namespace)")
    mnt = ctx.work / "mnt"
    mnt.mkdir()
    save = ctx.work / "saved"
    save.mkdir()
    if start == "fresh":
        cmd = '"$EXE" run %s --out "$MNT/run"' % " ".join("'%s'" % a for a in long_study())
        prepare = ""
    else:
        src = ctx.fixture("long_interrupted")
        prepare = 'cp -a "%s" "$MNT/run" || exit 98; ' % src
        cmd = '"$EXE" run --resume "$MNT/run"'
    script = ('mount -t tmpfs -o size=%dk tmpfs "$MNT" || exit 97; %s'
              '(ulimit -c 0; ulimit -v %d; exec %s); rc=$?; cp -a "$MNT/." "$SAVE/"; umount "$MNT"; exit $rc'
              % (kib, prepare, AS_LIMIT_KIB, cmd))
    p = ctx.spawn([], "run on a %d KiB tmpfs" % kib,
                  raw_argv=["unshare", "-m", "--propagation", "private", "/bin/sh", "-c", script],
                  env_extra={"EXE": ctx.probe.exe, "MNT": str(mnt), "SAVE": str(save)})
    r = p.wait(90)
    if r.code in (97, 98):
        r.checks = False
        ctx.abort("probe could not set up the tmpfs (exit %d)" % r.code)
    _after_io_failure(ctx, save / "run", r, "disk full (%d KiB tmpfs)" % kib)


# (name, the tmpfs's size in KiB)
cases(4, _disk_full, [
    ("disk_full_tmpfs_at_start", 120),
    ("disk_full_tmpfs_mid_run", 400),
    ("disk_full_tmpfs_at_checkpoint", 520),
])


@case(4, "disk_full_tmpfs_during_resume")
def _(ctx):
    src = ctx.fixture("long_interrupted")
    used = sum(p.stat().st_size for p in src.iterdir()) // 1024
    _disk_full(ctx, used + 60, start="resume")


# ================================================================================================
# (5) --resume with another study's (or another run's) checkpoint in the folder


def _foreign(ctx, folder_fixture, checkpoint_fixture=None, results_fixture=None, study=None, codes=(2,)):
    run = ctx.copy_fixture(folder_fixture)
    if checkpoint_fixture:
        shutil.copy2(ctx.fixture(checkpoint_fixture) / "checkpoint.h5", run / "checkpoint.h5")
    if results_fixture:
        shutil.copy2(ctx.fixture(results_fixture) / "results.h5", run / "results.h5")
    ctx.protect()
    r = ctx.run(["run", "--resume", run, *(study or [])], "resume", timeout=60)
    ctx.expect(r, set(codes))
    return run, r


# (name, the folder's fixture, the fixture whose checkpoint.h5 replaces the folder's, the one whose
# results.h5 does, the study on the command line)
cases(5, _foreign, [
    ("checkpoint_of_other_parameters_plain_resume", "long_interrupted", "long_visc_interrupted"),
    ("checkpoint_of_other_parameters_with_the_folders_study", "long_interrupted", "long_visc_interrupted", None,
     long_study()),
    ("checkpoint_of_other_scene", "long_interrupted", "shear_interrupted"),
    ("droplet_checkpoint_into_shear_folder", "shear_interrupted", "long_interrupted"),
    ("results_of_other_parameters_with_own_checkpoint", "long_interrupted", None, "long_visc_interrupted"),
    ("later_checkpoint_of_a_twin_run", "long_interrupted", "long_interrupted_late"),
    ("complete_runs_checkpoint_into_other_interrupted_folder", "long_visc_interrupted", "long_ref"),
])


@case(5, "checkpoint_replaced_by_a_results_file")
def _(ctx):
    run = ctx.copy_fixture("long_interrupted")
    shutil.copy2(run / "results.h5", run / "checkpoint.h5")
    ctx.expect_resume_refused(run)


@case(5, "earlier_checkpoint_of_a_twin_run")
def _(ctx):
    run, r = _foreign(ctx, "long_interrupted_late", checkpoint_fixture="long_interrupted", codes=(0, 2))
    if r.code == 0:
        ctx.protected = None
        if ctx.check_complete(run):
            ctx.check_same_as(run, "long_ref")


@case(5, "checkpoint_copied_into_empty_folder")
def _(ctx):
    run = ctx.work / "run"
    run.mkdir()
    shutil.copy2(ctx.fixture("long_interrupted") / "checkpoint.h5", run / "checkpoint.h5")
    ctx.expect_resume_refused(run)


@case(5, "checkpoint_copied_into_complete_other_folder")
def _(ctx):
    _foreign(ctx, "long_visc_ref", checkpoint_fixture="long_interrupted", codes=(0, 2))


# ================================================================================================
# (6) one flipped bit anywhere in checkpoint.h5's datasets is refused on resume


def flip_bit(path, k):
    """Flips one bit of one element of the k-th dataset (sorted, wrapping) in the file's raw bytes."""
    with h5py.File(path, "r") as f:
        names = []
        f.visititems(lambda n, o: names.append(n) if isinstance(o, h5py.Dataset) and o.size > 0 else None)
        names.sort()
        if not names:
            raise CaseAbort()
        name = names[k % len(names)]
        d = f[name]
        itemsize = d.dtype.itemsize
        rng = random.Random(7919 * k + 17)
        element = rng.randrange(d.size)
        bit = [0, 0, 1, 13, 51, 52, 62, 63][(k // len(names) * 3 + k) % 8] % (8 * itemsize)
        offset = d.id.get_offset()
        values = np.ascontiguousarray(d[()])
        raw = values.tobytes()
    how = "raw"
    data = Path(path).read_bytes()
    if offset is None:
        pos = data.find(raw)
        if pos >= 0 and data.find(raw, pos + 1) < 0:
            offset = pos
    flat = values.reshape(-1).copy()
    before = flat[element]
    element_bytes = bytearray(flat[element:element + 1].tobytes())
    element_bytes[bit // 8] ^= 1 << (bit % 8)
    after = np.frombuffer(bytes(element_bytes), dtype=values.dtype)[0]
    if offset is not None:
        byte = offset + element * itemsize + bit // 8
        with open(path, "r+b") as fh:
            fh.seek(byte)
            b = fh.read(1)[0]
            fh.seek(byte)
            fh.write(bytes([b ^ (1 << (bit % 8))]))
    else:
        how = "h5py"
        flat[element] = after
        with h5py.File(path, "r+") as f:
            f[name][...] = flat.reshape(values.shape)
    return "/%s[%d] bit %d (%s: %r -> %r)" % (name, element, bit, how, before, after)


def _bitflip(ctx, k):
    run = ctx.copy_fixture("long_interrupted")
    where = flip_bit(run / "checkpoint.h5", k)
    ctx.note(where)
    ctx.protect()
    r = ctx.run(["run", "--resume", run], "resume", timeout=40)
    if r.code == 0:
        ctx.fail("resumed silently from a checkpoint with a flipped bit at %s" % where)
    else:
        ctx.expect(r, {2}, "resume with a flipped bit at %s" % where)


for _k in range(20):
    case(6, "bitflip_%02d" % (_k + 1), timeout=60)(lambda ctx, k=_k: _bitflip(ctx, k))


def _flip_attribute(ctx, obj, name):
    run = ctx.copy_fixture("long_interrupted")
    with h5py.File(run / "checkpoint.h5", "r+") as f:
        value = np.float64(f[obj].attrs[name])
        flipped = np.frombuffer((value.tobytes()[0] ^ 1).to_bytes(1, "little") + value.tobytes()[1:], dtype="<f8")[0]
        f[obj].attrs[name] = flipped
    ctx.protect()
    r = ctx.run(["run", "--resume", run], "resume", timeout=40)
    if r.code == 0:
        ctx.fail("resumed silently with %s:%s changed in its last bit (%r -> %r)" % (obj, name, value, flipped))
    else:
        ctx.expect(r, {2})


# (name, the object, its attribute)
cases(6, _flip_attribute, [
    ("bitflip_attribute_checkpoint_time", "/checkpoint", "time"),
    ("bitflip_attribute_integrator_kinetic", "/checkpoint/integrator", "kinetic"),
    ("bitflip_attribute_parameter_viscosity", "/parameters/cell", "viscosity"),
])


# ================================================================================================
# (7) runs that cannot end or fit are refused quickly (run and params)

CANNOT_END = [
    ("density_1e-300", ["cell.density=1e-300"]),
    ("dt_5e-324", ["time.dt=5e-324"]),
    ("snapshot_interval_t_end_x_1e-12", ["output.snapshot_interval=%g" % (LONG_T_END * 1e-12)]),
    ("cell_core_cells_400", ["mesh.cell_core_cells=400"]),
    ("cell_core_cells_200_in_3d", ["mesh.dim=3", "mesh.cell_core_cells=200"]),
    ("substrate_400_200_100_in_3d", ["mesh.dim=3", "mesh.substrate_core_cells=400", "mesh.substrate_ring_layers=200",
                                     "mesh.substrate_layers=100"]),
    ("t_end_1e300", ["time.t_end=1e300"]),
    ("safety_1e-300", ["time.safety=1e-300"]),
    ("viscosity_1e300", ["cell.viscosity=1e300"]),
    ("youngs_modulus_1e300", ["substrate.youngs_modulus=1e300"]),
]


def _cannot_end_run(ctx, assignments):
    out = ctx.work / "new" / "run"
    r = ctx.run(["run", *long_study(*assignments), "--out", out], "run", timeout=QUICK)
    ctx.expect(r, {2})
    ctx.expect_quick(r)
    if (ctx.work / "new").exists():
        ctx.fail("the refused run left %s behind" % ("new/run" if out.exists() else "new/"))


def _cannot_end_params(ctx, assignments):
    r = ctx.run(["params", str(STUDIES / "droplet2d.toml"), *sets(*LONG_SETS, *assignments)], "params", timeout=QUICK)
    ctx.expect(r, {2})
    ctx.expect_quick(r)


for _name, _assignments in CANNOT_END:
    case(7, "run_" + _name, timeout=QUICK + 10)(lambda ctx, a=_assignments: _cannot_end_run(ctx, a))
    case(7, "params_" + _name, timeout=QUICK + 10)(lambda ctx, a=_assignments: _cannot_end_params(ctx, a))


# ================================================================================================
# (8) sweeps: a case that fails to start stops the sweep


def write_sweep(ctx, cases, base="shear", t_end=None, name="study.toml", extra=""):
    if base == "shear":
        text = '# probe sweep\npreset = "%s"\n[output]\ncheckpoint_every_steps = 50\n[time]\nt_end = %.3g\n' % (
            STUDIES / "demo_shear_drop2d.toml", t_end or 2e-8)
    else:
        text = ('# probe sweep\npreset = "%s"\n[mesh]\ncell_core_cells = 6\ncell_shell_layers = 3\n'
                'substrate_core_cells = 6\nsubstrate_ring_layers = 3\nsubstrate_layers = 2\n[output]\n'
                'checkpoint_every_steps = 50\n[time]\nt_end = %.3g\n' % (STUDIES / "droplet2d.toml", t_end or LONG_T_END))
    text += extra
    for case_name, assignments in cases:
        text += "[[sweep]]\nname = %s\nset = [%s]\n" % (json.dumps(case_name), ", ".join(json.dumps(a) for a in assignments))
    path = ctx.work / name
    path.write_text(text)
    return path


def _check_cases_complete(ctx, out, names=("a", "b")):
    for name in names:
        ctx.check_complete(out / name, "case " + name)


def _sweep_of_two(ctx, t_end, settle):
    """A sweep of two shear-drop cases 'a' and 'b' to t_end, -j 2, waited on until its output folder
    holds something and then `settle` s more: (its command's arguments, its process, the folder)."""
    study = write_sweep(ctx, [("a", []), ("b", [])], t_end=t_end)
    out = ctx.work / "out"
    args = ["run", study, "-j", "2", "--out", out, "-q"]
    p = ctx.spawn(args, "sweep")
    ctx.wait_for_entries(p, out, settle=settle)
    return args, p, out


def _sweep_stops(ctx, prepare_bad):
    """-j 2: a long case 'slow' and a case 'nogo' that cannot start. The sweep must stop: its exit
    code and one line naming the case (and its log when it ran); 'slow' stopped (SIGTERM, not
    completed), nothing left running."""
    race = ctx.fixture("race_calibration")
    slow_t = race * 2
    study = write_sweep(ctx, [("slow", ["time.t_end=%.3g" % slow_t]), ("nogo", [])], t_end=2e-8)
    out = ctx.work / "out"
    out.mkdir()
    prepare_bad(out)
    ctx.protect()
    ctx.allow_change("out/slow", "out/slow/*", "out/slow.log", "out/.*", "out/*lock*")
    r = ctx.run(["run", study, "-j", "2", "--out", out, "-q"], "sweep", timeout=60)
    if r.code == 0:
        ctx.fail("the sweep reported success with a case that could not start")
    else:
        ctx.expect(r, {2, 4} | IO_CODES, "sweep")
        if "nogo" not in ctx.message(r):
            ctx.fail("the sweep's message does not name the failing case 'nogo': %s" % r.brief())
        if (out / "nogo.log").is_file() and "nogo.log" not in ctx.message(r):
            ctx.fail("the sweep's message does not name the failing case's log: %s" % r.brief())
    slow_seconds = ctx.probe.race_seconds * 2
    if r.elapsed > 0.6 * slow_seconds + 2:
        ctx.fail("the sweep took %.1f s: it waited for the sibling instead of stopping it" % r.elapsed)
    slow = out / "slow" / "results.h5"
    if slow.is_file():
        status = status_of(slow)
        if status == "complete":
            ctx.fail("the sibling 'slow' ran to completion instead of being stopped")
        elif status == "running":
            ctx.fail("the sibling 'slow' left results.h5 status 'running' (not stopped by SIGTERM)")


@case(8, "sweep_case_folder_is_a_file", timeout=90)
def _(ctx):
    _sweep_stops(ctx, lambda out: (out / "nogo").write_text("a file where the case's folder goes\n"))


@case(8, "sweep_case_folder_holds_foreign_checkpoint", timeout=90)
def _(ctx):
    src = ctx.fixture("long_interrupted")
    _sweep_stops(ctx, lambda out: shutil.copytree(src, out / "nogo"))


@case(8, "sweep_case_folder_holds_garbage_checkpoint", timeout=90)
def _(ctx):
    def prepare(out):
        (out / "nogo").mkdir()
        ctx.corrupt(out / "nogo" / "checkpoint.h5", HDF5_SIGNATURE + b"\0" * 2000)
    _sweep_stops(ctx, prepare)


@case(8, "sweep_case_log_is_a_folder", timeout=90)
def _(ctx):
    _sweep_stops(ctx, lambda out: (out / "nogo.log").mkdir())


def _sweep_stopped_then_resumes(ctx, stop, code, what):
    """The sweep stopped by stop(p) must exit `code`; the same command again completes both cases."""
    args, p, out = _sweep_of_two(ctx, ctx.fixture("race_calibration"), 1.0)
    stop(p)
    r = p.wait(30)
    ctx.expect(r, {code}, what)
    r2 = ctx.run(args, "the same command again", timeout=100)
    if ctx.expect(r2, {0}, "the same command again"):
        _check_cases_complete(ctx, out)


# (name, how the sweep is stopped, its exit code then, what that is)
cases(8, _sweep_stopped_then_resumes, [
    ("sweep_sigterm_to_the_sweep_then_same_command_resumes", lambda p: p.send(signal.SIGTERM), 143,
     "sweep stopped by SIGTERM"),
    ("sweep_ctrl_c_to_the_group_then_same_command_resumes", lambda p: p.send_group(signal.SIGINT), 130,
     "sweep stopped by Ctrl-C"),
], timeout=150)


@case(8, "sweep_sigkill_of_the_sweep_then_rerun", timeout=150)
def _(ctx):
    args, p, out = _sweep_of_two(ctx, ctx.fixture("race_calibration") * 0.5, 0.5)
    p.send(signal.SIGKILL)
    p.wait(10)
    r = ctx.run(args, "rerun while the orphans may run", timeout=100)
    if r.code == 2:
        end = time.monotonic() + 40
        while procs_under(ctx.work) and time.monotonic() < end:
            time.sleep(0.2)
        r = ctx.run(args, "rerun after the orphans ended", timeout=100)
    if ctx.expect(r, {0}, r.label):
        _check_cases_complete(ctx, out)


@case(8, "sweep_with_a_failing_case_names_it", timeout=90)
def _(ctx):
    study = write_sweep(ctx, [("ok", []), ("blowup", ["time.dt=1e-8", "time.allow_unstable=true"])], t_end=2e-7)
    out = ctx.work / "out"
    r = ctx.run(["run", study, "-j", "2", "--out", out, "-q"], "sweep", timeout=60)
    if ctx.expect(r, {4}, "sweep with a case that fails") and "blowup" not in ctx.message(r) + r.out:
        ctx.fail("the sweep's output does not name the failed case")
    ctx.check_complete(out / "ok", "case ok")


# ================================================================================================
# (9) tampered checkpoint scalars are refused


def _tamper(edit):
    def tamper_case(ctx):
        run = ctx.copy_fixture("long_interrupted")
        with h5py.File(run / "checkpoint.h5", "r+") as f:
            edit(f)
        ctx.protect()
        r = ctx.run(["run", "--resume", run], "resume", timeout=30)
        if r.code == 0:
            ctx.fail("resumed from a tampered checkpoint (exit 0)")
        else:
            ctx.expect(r, {2}, "resume of a tampered checkpoint")
            ctx.expect_quick(r)
    return tamper_case


def _attr(obj, name, value):
    def edit(f):
        f[obj].attrs[name] = value
    return edit


def _dataset_edit(name, fn):
    def edit(f):
        data = f[name][()]
        fn(data)
        f[name][...] = data
    return edit


def _replace_dataset(name, fn):
    def edit(f):
        data = fn(f[name][()])
        del f[name]
        f.create_dataset(name, data=data)
    return edit


def _t_end_times(factor):
    return lambda f: f["/checkpoint"].attrs.__setitem__("time", np.float64(LONG_T_END * factor))


TAMPERS = [
    ("time_nan", _attr("/checkpoint", "time", np.float64("nan"))),
    ("time_inf", _attr("/checkpoint", "time", np.float64("inf"))),
    ("time_past_t_end", _t_end_times(2.0)),
    ("time_negative", _attr("/checkpoint", "time", np.float64(-1e-7))),
    ("dt_zero", _attr("/checkpoint", "dt", np.float64(0.0))),
    ("dt_negative", _attr("/checkpoint", "dt", np.float64(-4e-10))),
    ("dt_nan", _attr("/checkpoint", "dt", np.float64("nan"))),
    ("dt_above_critical", _attr("/checkpoint", "dt", np.float64(1.0))),
    ("dt_denormal", _attr("/checkpoint", "dt", np.float64(5e-324))),
    ("step_negative", _attr("/checkpoint", "step", np.int64(-5))),
    ("step_huge", _attr("/checkpoint", "step", np.int64(2 ** 62))),
    ("next_snapshot_negative", _attr("/checkpoint", "next_snapshot", np.int64(-1))),
    ("next_snapshot_huge", _attr("/checkpoint", "next_snapshot", np.int64(10 ** 9))),
    ("series_rows_beyond_results", _attr("/checkpoint", "series_rows", np.int64(10 ** 6))),
    ("series_rows_negative", _attr("/checkpoint", "series_rows", np.int64(-1))),
    ("measure_rows_beyond_results", _attr("/checkpoint", "measure_rows", np.int64(10 ** 6))),
    ("dim_3", _attr("/checkpoint", "dim", np.int64(3))),
    ("dim_0", _attr("/checkpoint", "dim", np.int64(0))),
    ("parameter_viscosity_negative", _attr("/parameters/cell", "viscosity", np.float64(-1.0))),
    ("parameter_density_zero", _attr("/parameters/cell", "density", np.float64(0.0))),
    ("parameter_t_end_nan", _attr("/parameters/time", "t_end", np.float64("nan"))),
    ("parameter_series_every_steps_zero", _attr("/parameters/output", "series_every_steps", np.int64(0))),
    ("parameter_checkpoint_every_steps_negative", _attr("/parameters/output", "checkpoint_every_steps", np.int64(-50))),
    ("parameter_huge_mesh", lambda f: (f["/parameters/mesh"].attrs.__setitem__("cell_core_cells", np.int64(100000)))),
    ("parameter_dt_denormal", _attr("/parameters/time", "dt", np.float64(5e-324))),
    ("parameter_unknown_material", _attr("/parameters/substrate", "material", "granite")),
    ("integrator_limit_count_huge", _attr("/checkpoint/integrator", "limit_count", np.int64(10 ** 15))),
    ("integrator_term_count_wrong", _attr("/checkpoint/integrator", "term_count", np.int64(99))),
    ("integrator_kinetic_nan", _attr("/checkpoint/integrator", "kinetic", np.float64("nan"))),
    ("integrator_binding_dt_negative", _attr("/checkpoint/integrator/binding", "dt", np.float64(-1.0))),
    ("integrator_steps_since_limits_negative", _attr("/checkpoint/integrator", "steps_since_limits", np.int64(-7))),
    ("terms_count_huge", _attr("/checkpoint/terms", "count", np.int64(10 ** 9))),
    ("bodies_names_count_zero", _attr("/checkpoint/bodies", "names_count", np.int64(0))),
    ("time_stored_as_text", _attr("/checkpoint", "time", "soon")),
    ("dt_attribute_deleted", lambda f: f["/checkpoint"].attrs.__delitem__("dt")),
    ("velocity_dataset_deleted", lambda f: f.__delitem__("/checkpoint/bodies/cell/v")),
    ("position_nan", _dataset_edit("/checkpoint/bodies/cell/x", lambda a: a.__setitem__((0, 0), np.nan))),
    ("velocity_inf", _dataset_edit("/checkpoint/bodies/cell/v", lambda a: a.__setitem__((3, 1), np.inf))),
    ("mass_negative", _dataset_edit("/checkpoint/bodies/cell/mass", lambda a: a.__setitem__(0, -abs(a[0])))),
    ("mass_zero", _dataset_edit("/checkpoint/bodies/substrate/mass", lambda a: a.__setitem__(5, 0.0))),
    ("positions_one_row_short", _replace_dataset("/checkpoint/bodies/cell/x", lambda a: a[:-1])),
    ("snapshot_times_in_the_future", _dataset_edit("/checkpoint/output/snapshot_times",
                                                   lambda a: a.__setitem__(-1, 1.0))),
]

for _name, _edit in TAMPERS:
    case(9, _name, timeout=45)(_tamper(_edit))


@case(9, "control_untampered_checkpoint_resumes_bitwise")
def _(ctx):
    run = ctx.copy_fixture("long_interrupted")
    ctx.resume_to_reference(run)


@case(9, "wall_seconds_nan_no_crash")
def _(ctx):
    run = ctx.copy_fixture("long_interrupted")
    with h5py.File(run / "checkpoint.h5", "r+") as f:
        f["/checkpoint"].attrs["wall_seconds"] = np.float64("nan")
    ctx.protect()
    r = ctx.run(["run", "--resume", run], "resume")
    if ctx.expect(r, {0, 2}) and r.code == 0:
        ctx.protected = None
        ctx.check_complete(run)


# ================================================================================================
# (10) a refused resume does not modify results.h5


def _refused_resume(ctx, prepare, args_after=(), as_nobody=False, codes=(2,), timeout=40):
    """--resume of an interrupted run's folder after prepare(run), with args_after: exit in `codes`."""
    run = ctx.copy_fixture("long_interrupted")
    prepare(run)
    ctx.protect()
    r = ctx.run(["run", "--resume", run, *args_after], "resume", timeout=timeout, as_nobody=as_nobody)
    ctx.expect(r, set(codes))
    return run, r


def _resume_with_arguments_refused(ctx, args_after):
    _refused_resume(ctx, lambda run: None, args_after)


cases(10, _resume_with_arguments_refused, [
    ("resume_with_a_different_study_on_the_command_line", long_study("cell.viscosity=0.02")),
    ("resume_with_set_but_no_study", sets("cell.viscosity=0.02")),
])


@case(10, "resume_results_missing_a_series")
def _(ctx):
    def prepare(run):
        with h5py.File(run / "results.h5", "r+") as f:
            del f["/series/dt_s"]
    _refused_resume(ctx, prepare)


@case(10, "resume_results_series_shorter_than_checkpoint")
def _(ctx):
    def prepare(run):
        with h5py.File(run / "results.h5", "r+") as f:
            for name in f["/series"]:
                d = f["/series/" + name]
                # Shorter than any checkpoint counts (it always counts the t = 0 row at least).
                if d.maxshape[0] is None and d.shape[0] > 0:
                    d.resize(0, axis=0)
    _refused_resume(ctx, prepare)


@case(10, "resume_results_is_a_text_file")
def _(ctx):
    _refused_resume(ctx, lambda run: ctx.corrupt(run / "results.h5", b"not a results file\n"))


@case(10, "resume_results_read_only_for_the_user")
def _(ctx):
    def prepare(run):
        for p in [run] + list(run.iterdir()):
            os.chown(p, NOBODY, NOBODY)
        os.chown(run / "results.h5", 0, 0)
        os.chmod(run / "results.h5", 0o444)
    _refused_resume(ctx, prepare, as_nobody=True, codes={2} | IO_CODES)


@case(10, "resume_folder_read_only_for_the_user")
def _(ctx):
    _refused_resume(ctx, lambda run: os.chmod(run, 0o755), as_nobody=True, codes={2} | IO_CODES)


@case(10, "resume_xdmf_is_a_folder")
def _(ctx):
    run, r = _refused_resume(ctx, lambda run: _made_a_folder(ctx, run / "results.xdmf"), codes={2} | IO_CODES)
    if r.code == 2:
        ctx.check_unchanged()
    ctx.protected = None  # an I/O failure may have written; the checkpoint must still resume
    (run / "results.xdmf").rmdir()
    ctx.resume_to_reference(run, what="resume once results.xdmf is a file again")


# ================================================================================================
# (11) degenerate geometry is refused, leaving no empty folder

DEGENERATE = [
    ("cell_radius_1e-300", ["cell.radius=1e-300"]),
    ("cell_radius_1e300", ["cell.radius=1e300"]),
    ("adhesion_sigma0_1e-300", ["adhesion.sigma0=1e-300"]),
    ("adhesion_sigma0_1e300", ["adhesion.sigma0=1e300"]),
    ("initial_gap_1e300", ["cell.initial_gap=1e300"]),
    ("substrate_radius_1e-300", ["substrate.radius=1e-300"]),
    ("substrate_thickness_1e300", ["substrate.thickness=1e300"]),
    # Not here: cell.initial_gap = 1e-300 m is a touching start, as legal as 0 (the range [0, 1] m).
]

for _name, _assignments in DEGENERATE:
    case(11, "run_" + _name, timeout=QUICK + 10)(lambda ctx, a=_assignments: _cannot_end_run(ctx, a))
for _name, _assignments in DEGENERATE[:4]:
    case(11, "params_" + _name, timeout=QUICK + 10)(lambda ctx, a=_assignments: _cannot_end_params(ctx, a))


# ================================================================================================
# (12) sweep cases are all checked before any starts


def _sweep_refused_up_front(ctx, cases, needle, base="shear", as_nobody=False, out=None, timeout=15.0):
    study = write_sweep(ctx, cases, base=base)
    if as_nobody:
        os.chmod(study, 0o644)
    out = out or ctx.work / "out"
    ctx.protect()
    r = ctx.run(["run", study, "-j", "2", "--out", out, "-q"], "sweep", timeout=timeout, as_nobody=as_nobody)
    ctx.expect(r, {2}, "sweep")
    ctx.expect_quick(r, seconds=timeout)
    if r.code == 2 and needle and needle not in ctx.message(r):
        ctx.fail("the refusal does not name %r: %s" % (needle, r.brief()))
    if out.exists() and any(out.iterdir()):
        ctx.fail("cases started before the refusal: %s holds %s" % (out.name, sorted(p.name for p in out.iterdir())[:4]))
    return r


# (name, the sweep's cases, what the refusal must name)
cases(12, _sweep_refused_up_front, [
    ("dt_above_critical_in_the_last_case", [("one", []), ("two", []), ("late", ["time.dt=1e-6"])], "late"),
    ("case_name_collides_with_another_cases_log", [("a", []), ("a.log", [])], "a.log"),
    ("case_name_of_300_characters", [("ok", []), ("n" * 300, [])], "n" * 20),
    ("case_name_of_252_characters_log_name_too_long", [("ok", []), ("m" * 252, [])], "m" * 20),
])


@case(12, "read_only_out_folder")
def _(ctx):
    out = _read_only_folder(ctx) / "out"
    _sweep_refused_up_front(ctx, [("ok", []), ("two", [])], "/ro", as_nobody=True, out=out)


cases(12, _sweep_refused_up_front, [
    ("degenerate_geometry_in_the_last_case", [("one", []), ("tiny", ["cell.radius=1e-300"])], "tiny"),
])
cases(12, _sweep_refused_up_front, [
    ("huge_mesh_in_the_last_case", [("one", []), ("huge", ["mesh.dim=3", "mesh.cell_core_cells=200"])], "huge"),
    ("unreachable_snapshots_in_the_last_case", [("one", []), ("flood", ["output.snapshot_interval=2e-20"])], "flood"),
], timeout=30)


@case(12, "out_is_a_file")
def _(ctx):
    target = ctx.work / "file"
    target.write_text("not a folder\n")
    study = write_sweep(ctx, [("a", []), ("b", [])])
    ctx.protect()
    r = ctx.run(["run", study, "--out", target, "-q"], "sweep", timeout=20)
    ctx.expect(r, {2})


@case(12, "two_thousand_cases_last_one_bad", timeout=60)
def _(ctx):
    cases = [("c%04d" % i, ["cell.viscosity=%g" % (0.01 + i * 1e-6)]) for i in range(1999)]
    cases.append(("final_case", ["cell.viscosity=-1"]))
    _sweep_refused_up_front(ctx, cases, "final_case", timeout=40)


# ================================================================================================
# (13) SIGTERM / SIGINT during start-up: a resumable state or nothing, and a message


def _startup_signal(ctx, sig, delay, resume=False, anchor="exec"):
    """The signal `delay` s after the program was exec'd (anchor "exec") or after the run's folder
    (a fresh run) or one of its files (a resume) first changed (anchor "disk"). Expected: exit
    128 + signal with a message on stderr, and either a resumable state (--resume finishes bitwise
    as the uninterrupted run) or nothing (a fresh run then starts normally). A death by the signal
    itself is tolerated only while nothing on disk was touched: the program may not have reached
    main() yet (the dynamic loader), where no handler can exist."""
    if resume:
        run = ctx.copy_fixture("long_interrupted")
        p = ctx.spawn(["run", "--resume", run], "resume")
    else:
        ctx.fixture("long_ref")
        run = ctx.work / "run"
        p = ctx.spawn(["run", *long_study(), "--out", run], "run")
    before = tree_state(ctx.work)
    if not p.wait_exec():
        ctx.abort("the program did not start: %s" % p.result.brief())
    if anchor == "disk":
        end = time.monotonic() + 20
        while p.alive() and time.monotonic() < end and tree_state(ctx.work) == before:
            time.sleep(0.0002)
    if delay:
        time.sleep(delay)
    touched = tree_state(ctx.work) != before
    p.send(sig)
    r = p.wait(30)
    touched = touched or tree_state(ctx.work) != before
    expected = 128 + sig
    name = signal.Signals(sig).name
    if r.code == 0:
        ctx.fail("inconclusive: the run finished before the signal")
        return
    if r.sig == sig and not touched:
        r.allowed_signals.add(sig)  # before main(): nothing written, nothing to say
    elif ctx.expect(r, {expected}, "stopped by %s %.0f ms after %s"
                    % (name, delay * 1000, "exec" if anchor == "exec" else "the first write")):
        if not first_line(r.err):
            ctx.fail("no message on stderr after %s" % name)
    if (run / "checkpoint.h5").is_file():
        ctx.resume_to_reference(run, what="resume after the signal")
    elif (run / "results.h5").exists():
        ctx.fail("results.h5 left without a checkpoint (status %r): neither resumable nor nothing"
                 % status_of(run / "results.h5"))
    else:
        r2 = ctx.run(["run", *long_study(), "--out", run], "fresh run after nothing was left")
        if ctx.expect(r2, {0}) and ctx.check_complete(run):
            ctx.check_same_as(run, "long_ref", "the fresh run")


for _sig, _delay, _resume, _anchor in [
        (signal.SIGTERM, 0.0, False, "exec"), (signal.SIGTERM, 0.005, False, "exec"),
        (signal.SIGTERM, 0.0, False, "disk"), (signal.SIGTERM, 0.001, False, "disk"),
        (signal.SIGTERM, 0.005, False, "disk"), (signal.SIGTERM, 0.02, False, "disk"),
        (signal.SIGTERM, 0.06, False, "disk"), (signal.SIGINT, 0.0, False, "disk"),
        (signal.SIGINT, 0.01, False, "disk"), (signal.SIGTERM, 0.0, True, "exec"),
        (signal.SIGTERM, 0.0, True, "disk"), (signal.SIGTERM, 0.003, True, "disk"),
        (signal.SIGINT, 0.001, True, "disk")]:
    case(13, "%s_%s_%dms_after_%s" % (signal.Signals(_sig).name.lower(), "resume" if _resume else "run", _delay * 1000,
                                      "exec" if _anchor == "exec" else "first_write"),
         timeout=90)(lambda ctx, s=_sig, d=_delay, rs=_resume, a=_anchor: _startup_signal(ctx, s, d, rs, a))


# ================================================================================================
# (14) empty folder names


def _empty_out_refused(ctx, out_args, option):
    """`run STUDY out_args`, an empty --out written as `option`, is refused (exit 2) without writing
    the default runs/."""
    r = ctx.run(["run", *short_study(), *out_args], "run " + option, timeout=QUICK)
    ctx.expect(r, {2})
    if (ctx.work / "runs").exists():
        ctx.fail("%s wrote runs/ in the working folder" % option)


cases(14, _empty_out_refused, [
    ("run_out_empty", ["--out", ""], "--out ''"),
    ("run_out_equals_empty", ["--out="], "--out="),
])


@case(14, "resume_empty")
def _(ctx):
    ctx.expect(ctx.run(["run", "--resume", ""], "run --resume ''", timeout=QUICK), {2})


@case(14, "resume_empty_with_study")
def _(ctx):
    r = ctx.run(["run", "--resume", "", *short_study()], "run --resume '' STUDY", timeout=QUICK)
    ctx.expect(r, {2})
    if (ctx.work / "runs").exists():
        ctx.fail("--resume '' started a run into runs/")


@case(14, "run_empty_study_path")
def _(ctx):
    r = ctx.run(["run", "", "-q", "--out", ctx.work / "run"], "run ''", timeout=QUICK)
    ctx.expect(r, {2})


@case(14, "params_empty_study_path")
def _(ctx):
    ctx.expect(ctx.run(["params", ""], "params ''", timeout=QUICK), {2})


@case(14, "case_empty_name")
def _(ctx):
    study = write_sweep(ctx, [("a", [])])
    ctx.expect(ctx.run(["run", study, "--case", "", "-q", "--out", ctx.work / "run"], "--case ''", timeout=QUICK), {2})


# ================================================================================================
# (15) a checkpoint from another code version


def _set_text(path, obj, name, value):
    with h5py.File(path, "r+") as f:
        cset = f[obj].attrs.get_id(name).get_type().get_cset() if name in f[obj].attrs else h5py.h5t.CSET_ASCII
        encoding = "ascii" if cset == h5py.h5t.CSET_ASCII else "utf-8"
        f[obj].attrs.create(name, value, dtype=h5py.string_dtype(encoding))


def _version_case(ctx, edit, allow=False, codes=(2,), fixture="long_interrupted"):
    if allow:
        ctx.require_option("run", "--allow-version-change")
    run = ctx.copy_fixture(fixture)
    edit(run)
    ctx.protect()
    r = ctx.run(["run", "--resume", run, *(["--allow-version-change"] if allow else [])], "resume")
    if allow:
        ctx.flag_understood(r, "--allow-version-change")
    if r.code == 0 and 0 not in codes:
        ctx.fail("resumed a checkpoint of another code version without --allow-version-change")
    else:
        ctx.expect(r, set(codes))
    if r.code == 0:
        ctx.protected = None
        if ctx.check_complete(run) and fixture == "long_interrupted":
            ctx.check_same_as(run, "long_ref")
    return r


def _provenance_changed(ctx, file_name, name, value, allow=False, codes=(2,)):
    """_version_case with the /provenance attribute `name` of the folder's `file_name` set to `value`."""
    return _version_case(ctx, lambda run: _set_text(run / file_name, "/provenance", name, value), allow=allow,
                         codes=codes)


# (name, the file, the attribute, its new text, --allow-version-change, the exit codes accepted)
cases(15, _provenance_changed, [
    ("version_changed", "checkpoint.h5", "version", "0.0.9"),
    ("git_hash_changed", "checkpoint.h5", "git_hash", "000000000000"),
    ("version_changed_with_allow_version_change", "checkpoint.h5", "version", "0.0.9", True, (0,)),
    ("git_hash_changed_with_allow_version_change", "checkpoint.h5", "git_hash", "000000000000", True, (0,)),
])


@case(15, "git_hash_deleted")
def _(ctx):
    def edit(run):
        with h5py.File(run / "checkpoint.h5", "r+") as f:
            del f["/provenance"].attrs["git_hash"]
    _version_case(ctx, edit)


@case(15, "version_stored_as_integer")
def _(ctx):
    def edit(run):
        with h5py.File(run / "checkpoint.h5", "r+") as f:
            f["/provenance"].attrs["version"] = np.int64(2)
    _version_case(ctx, edit)


@case(15, "allow_version_change_does_not_allow_another_study")
def _(ctx):
    def edit(run):
        shutil.copy2(ctx.fixture("long_visc_interrupted") / "checkpoint.h5", run / "checkpoint.h5")
        _set_text(run / "checkpoint.h5", "/provenance", "version", "0.0.9")
    r = _version_case(ctx, edit, allow=True, codes=(2,))
    if r.code == 0:
        ctx.fail("--allow-version-change let another study's checkpoint resume")


@case(15, "control_same_version_rewritten_resumes")
def _(ctx):
    def edit(run):
        with h5py.File(run / "checkpoint.h5", "r") as f:
            version = f["/provenance"].attrs["version"]
        _set_text(run / "checkpoint.h5", "/provenance", "version",
                  version.decode() if isinstance(version, bytes) else str(version))
    _version_case(ctx, edit, codes=(0,))


@case(15, "results_version_changed_only")
def _(ctx):
    _provenance_changed(ctx, "results.h5", "version", "0.0.9", codes=(0, 2))


# ================================================================================================
# (16) one line per refusal, control characters escaped, messages that do not mislead


def _one_line_refusal(ctx, args, label, timeout=QUICK, needle=None, forbid=None, as_nobody=False):
    r = ctx.run(args, label, timeout=timeout, as_nobody=as_nobody)
    ctx.expect(r, {2})
    ctx.expect_quick(r, seconds=timeout)
    message = first_line(ctx.message(r))
    if r.code == 2 and needle and not re.search(needle, message):
        ctx.fail("misleading message (expected /%s/): %s" % (needle, short(message)))
    if r.code == 2 and forbid and re.search(forbid, message):
        ctx.fail("misleading message (/%s/): %s" % (forbid, short(message)))
    return r


def _params_refusal(ctx, path, label, **kw):
    """_one_line_refusal of `params path`."""
    return _one_line_refusal(ctx, ["params", path], label, **kw)


def _set_refusal(ctx, assignment, label):
    """_one_line_refusal of `params --set assignment`."""
    return _one_line_refusal(ctx, ["params", "--set", assignment], label)


def _study_refusal(ctx, text, label, **kw):
    """_one_line_refusal of `params s.toml`, s.toml holding `text`."""
    (ctx.work / "s.toml").write_text(text)
    return _params_refusal(ctx, ctx.work / "s.toml", label, **kw)


def _fake_results_refusal(ctx, data, label, forbid):
    """_one_line_refusal of `params run/results.h5`, a file holding `data` that is no HDF5 file: the
    message must say what the file is not, and not match `forbid`."""
    (ctx.work / "run").mkdir()
    ctx.corrupt(ctx.work / "run" / "results.h5", data)
    _params_refusal(ctx, ctx.work / "run" / "results.h5", label,
                    needle=r"HDF5|not a cellspread|results file|checkpoint file", forbid=forbid)


# (name, the assignment, what it is)
cases(16, _set_refusal, [
    ("set_newline_in_key", "cell.den\nsity=1", "params --set key with a newline"),
    ("set_newline_in_value", "cell.density=1\n2", "params --set value with a newline"),
    ("set_escape_sequence_in_value", "cell.density=\x1b[31m1", "params --set value with ESC"),
])


@case(16, "set_bell_and_carriage_return_in_key_of_a_run")
def _(ctx):
    _one_line_refusal(ctx, ["run", *short_study(), "--set", "cell.\x07den\rsity=1", "--out", ctx.work / "run"],
                      "run --set key with BEL and CR")


@case(16, "set_unicode_key")
def _(ctx):
    _set_refusal(ctx, "cell.d\u00e9nsit\u00e9=1", "params --set unicode key")


@case(16, "study_path_with_newline")
def _(ctx):
    _params_refusal(ctx, str(ctx.work / "no\nsuch.toml"), "params missing study with a newline")


# (name, the study's text, what it is)
cases(16, _study_refusal, [
    ("study_key_with_control_character", '[cell]\n"den\\u0007sity" = 1000\n', "params study key with BEL"),
    ("study_section_with_escape_sequence", '["\\u001b[2Jcell"]\ndensity = 1000\n', "params study section with ESC"),
    ("study_string_value_with_newline", '[substrate]\nmaterial = "granite\\nrock"\n',
     "params study value with a newline"),
])


@case(16, "out_path_with_newline_refused_run")
def _(ctx):
    _one_line_refusal(ctx, ["run", *short_study("time.dt=1"), "--out", ctx.work / "a\nb"],
                      "run refused into a folder with a newline")


@case(16, "out_is_a_file_whose_name_has_a_newline")
def _(ctx):
    target = ctx.work / "f\ni"
    target.write_text("x\n")
    ctx.protect()
    _one_line_refusal(ctx, ["run", *short_study(), "--out", target], "run --out file with a newline")


@case(16, "resume_folder_with_newline")
def _(ctx):
    _one_line_refusal(ctx, ["run", "--resume", ctx.work / "no\nsuch"], "resume of a folder with a newline")


@case(16, "case_name_with_newline_on_the_command_line")
def _(ctx):
    study = write_sweep(ctx, [("a", [])])
    _one_line_refusal(ctx, ["run", study, "--case", "a\nb", "-q", "--out", ctx.work / "run"], "--case with a newline")


@case(16, "sweep_case_name_with_newline_in_the_study")
def _(ctx):
    study = write_sweep(ctx, [("a\nb", [])])
    _one_line_refusal(ctx, ["run", study, "-q", "--out", ctx.work / "out"], "sweep case name with a newline")


@case(16, "unknown_option_with_escape_sequence")
def _(ctx):
    _one_line_refusal(ctx, ["run", "--\x1b[2J"], "unknown option with ESC")


@case(16, "preset_is_the_studys_folder")
def _(ctx):
    _study_refusal(ctx, 'preset = "."\n', "preset '.'", needle=r"folder|director", forbid=r"not found")


@case(16, "preset_is_a_subfolder")
def _(ctx):
    (ctx.work / "presets").mkdir()
    _study_refusal(ctx, 'preset = "presets"\n', "preset 'presets'", needle=r"folder|director", forbid=r"not found")


@case(16, "dangling_symlink_out")
def _(ctx):
    link = ctx.work / "link"
    link.symlink_to(ctx.work / "nowhere" / "target")
    r = ctx.run(["run", *short_study(), "--out", link], "run --out dangling symlink")
    if ctx.expect(r, {0, 2}):
        if r.code == 0:
            ctx.check_complete(link)
        elif not re.search(r"symlink|symbolic link|dangling|broken link|points to",
                           first_line(ctx.message(r)).replace("link", "")):
            ctx.fail("misleading message for a dangling symlink: %s" % short(first_line(r.err)))


@case(16, "array_of_tables_cell_in_a_study")
def _(ctx):
    _study_refusal(ctx, "[[cell]]\ndensity = 1000\n", "params [[cell]]", needle=r"\[\[cell\]\]|array|table",
                   forbid=r"keys belong in a section")


# (name, the file's bytes, what it is, what the message must not say)
cases(16, _fake_results_refusal, [
    ("params_text_file_named_results_h5", b"hello\n", "params text results.h5", r"TOML"),
    ("params_empty_file_named_results_h5", b"", "params empty results.h5", r"study file is empty"),
])


@case(16, "params_truncated_results_h5")
def _(ctx):
    run = ctx.copy_fixture("long_ref")
    _truncated_to_half(ctx, run / "results.h5")
    _params_refusal(ctx, run / "results.h5", "params truncated results.h5")


@case(16, "params_hdf5_with_wrong_parameter_types")
def _(ctx):
    path = ctx.work / "fake.h5"
    with h5py.File(path, "w") as f:
        f.create_group("/parameters/cell").attrs["density"] = "heavy"
        f.create_group("/parameters/mesh").attrs["dim"] = np.float64(2.5)
        f.create_group("/provenance").attrs["status"] = "complete"
    ctx.broken.add(str(path))
    _params_refusal(ctx, path, "params HDF5 with wrong types")


@case(16, "params_of_a_checkpoint_with_a_flipped_bit")
def _(ctx):
    run = ctx.copy_fixture("long_interrupted")
    flip_bit(run / "checkpoint.h5", 3)
    r = ctx.run(["params", run / "checkpoint.h5"], "params of a damaged checkpoint")
    ctx.expect(r, {0, 2})


@case(16, "study_is_a_folder")
def _(ctx):
    (ctx.work / "s.toml").mkdir()
    _params_refusal(ctx, ctx.work / "s.toml", "params folder", needle=r"folder|director")


@case(16, "study_is_a_fifo", timeout=QUICK + 10)
def _(ctx):
    os.mkfifo(ctx.work / "s.toml")
    _one_line_refusal(ctx, ["run", ctx.work / "s.toml", "-q", "--out", ctx.work / "run"], "run FIFO study")


@case(16, "study_is_dev_zero", timeout=QUICK + 10)
def _(ctx):
    _params_refusal(ctx, "/dev/zero", "params /dev/zero")


@case(16, "study_is_dev_null")
def _(ctx):
    _params_refusal(ctx, "/dev/null", "params /dev/null")


def _loop_refusal(ctx, refer, label):
    """_one_line_refusal of `params a.toml`, where a.toml and b.toml refer to each other:
    refer(path, other) makes the study at path refer to the one named other."""
    refer(ctx.work / "a.toml", "b.toml")
    refer(ctx.work / "b.toml", "a.toml")
    _params_refusal(ctx, ctx.work / "a.toml", label)


@case(16, "study_is_a_symlink_loop")
def _(ctx):
    _loop_refusal(ctx, lambda path, other: path.symlink_to(other), "params symlink loop")


@case(16, "study_unreadable_for_the_user")
def _(ctx):
    path = ctx.work / "s.toml"
    path.write_text("[cell]\ndensity = 1000\n")
    os.chmod(path, 0o000)
    _params_refusal(ctx, path, "params unreadable study", as_nobody=True)


@case(16, "preset_cycle")
def _(ctx):
    _loop_refusal(ctx, lambda path, other: path.write_text('preset = "%s"\n' % other), "params preset cycle")


@case(16, "preset_chain_deeper_than_allowed")
def _(ctx):
    for i in range(12):
        (ctx.work / ("p%d.toml" % i)).write_text('preset = "p%d.toml"\n' % (i + 1))
    (ctx.work / "p12.toml").write_text("[cell]\ndensity = 1000\n")
    _params_refusal(ctx, ctx.work / "p0.toml", "params 12 presets deep")


cases(16, _study_refusal, [
    ("deeply_nested_toml_array", "[cell]\ndensity = " + "[" * 100000 + "]" * 100000 + "\n",
     "params 100000 nested arrays"),
    ("deeply_nested_inline_tables", "[cell]\ndensity = " + "{a=" * 50000 + "1" + "}" * 50000 + "\n",
     "params 50000 nested tables"),
    ("study_value_1e309", "[cell]\ndensity = 1e309\n", "params density 1e309"),
])
cases(16, _set_refusal, [
    ("set_integer_beyond_int64", "mesh.cell_core_cells=99999999999999999999", "--set beyond int64"),
    ("set_integer_2147483648", "output.series_every_steps=2147483648", "--set 2^31"),
    ("set_inline_table_value", "cell.density={a=1}", "--set inline table"),
    ("set_real_1e400_by_set", "time.t_end=1e400", "--set 1e400"),
])


# ================================================================================================
# (17) figures --draw-only with nothing to draw


def _draw_only(ctx, out, extra=(), make=None):
    if make:
        make(out)
    ctx.protect()
    r = ctx.run(["figures", "--draw-only", "--out", out, *extra], "figures --draw-only", timeout=120)
    if r.code == 4:
        ctx.fail("figures --draw-only with nothing to draw exited 4")
    else:
        ctx.expect(r, {0, 2})
    if (out / "REPORT.md").exists():
        ctx.fail("wrote REPORT.md with nothing to draw")
    pngs = sorted(p.name for p in out.rglob("*.png")) if out.exists() else []
    if pngs:
        ctx.fail("wrote figures with nothing to draw: %s" % ", ".join(pngs[:3]))
    return r


def _draw_only_empty_folder(ctx, extra=()):
    _draw_only(ctx, ctx.work / "empty", extra, make=lambda out: out.mkdir())


@case(17, "draw_only_empty_folder", timeout=150)
def _(ctx):
    _draw_only_empty_folder(ctx)


@case(17, "draw_only_missing_folder", timeout=150)
def _(ctx):
    r = _draw_only(ctx, ctx.work / "missing")
    if r.code == 2 and (ctx.work / "missing").exists():
        ctx.fail("a refused figures command left the folder behind")


cases(17, _draw_only_empty_folder, [
    ("draw_only_only_speed_empty", ["--only", "speed"]),
    ("draw_only_only_paper_empty", ["--only", "paper"]),
], timeout=150)


@case(17, "draw_only_empty_data_subfolders", timeout=150)
def _(ctx):
    def make(out):
        for sub in ("data/fig7_9", "data/fig10_12", "data/speed", "figures"):
            (out / sub).mkdir(parents=True)
    _draw_only(ctx, ctx.work / "empty", make=make)


@case(17, "draw_only_out_is_a_file")
def _(ctx):
    target = ctx.work / "file"
    target.write_text("x\n")
    ctx.protect()
    ctx.expect(ctx.run(["figures", "--draw-only", "--out", target], "figures --out FILE", timeout=60), {2})


@case(17, "figures_jobs_zero")
def _(ctx):
    ctx.expect(ctx.run(["figures", "--draw-only", "-j", "0", "--out", ctx.work / "x"], "figures -j 0",
                       timeout=QUICK), {2})
    if (ctx.work / "x").exists():
        ctx.fail("figures -j 0 created its folder")


# ================================================================================================
# beyond the seventeen classes


def _short_run_refused(ctx, out, label, as_nobody=False, protect=True):
    """A run of the short study into `out` is refused (exit 2); with `protect`, the case's files
    are left as they were."""
    if protect:
        ctx.protect()
    ctx.expect(ctx.run(["run", *short_study(), "--out", out], label, as_nobody=as_nobody), {2})


@case(0, "out_is_a_regular_file")
def _(ctx):
    target = ctx.work / "file"
    target.write_text("precious\n")
    _short_run_refused(ctx, target, "run --out FILE")


@case(0, "out_is_dev_null")
def _(ctx):
    _short_run_refused(ctx, "/dev/null", "run --out /dev/null", protect=False)


@case(0, "out_under_a_read_only_folder")
def _(ctx):
    _short_run_refused(ctx, _read_only_folder(ctx) / "run", "run as nobody", as_nobody=True)


@case(0, "out_is_an_existing_read_only_folder")
def _(ctx):
    _short_run_refused(ctx, _read_only_folder(ctx), "run as nobody", as_nobody=True)


@case(0, "out_is_root_folder_for_the_user")
def _(ctx):
    _short_run_refused(ctx, "/", "run --out / as nobody", as_nobody=True, protect=False)


@case(0, "out_inside_a_run_folders_file")
def _(ctx):
    run = ctx.copy_fixture("short_complete")
    _short_run_refused(ctx, run / "results.h5" / "sub", "run --out results.h5/sub")


def _damaged_resume_refused(ctx, file_name, damage, timeout=60.0):
    """--resume of an interrupted run whose `file_name` damage(ctx, path) spoiled is refused (exit
    2), the folder's files left as they were."""
    _refused_resume(ctx, lambda run: damage(ctx, run / file_name), timeout=timeout)


# (name, the file, what is done to it)
cases(0, _damaged_resume_refused, [
    ("resume_results_deleted", "results.h5", lambda ctx, path: path.unlink()),
    ("resume_results_truncated_to_half", "results.h5", _truncated_to_half),
    ("resume_checkpoint_truncated_to_half", "checkpoint.h5", _truncated_to_half),
    ("resume_checkpoint_empty", "checkpoint.h5", lambda ctx, path: ctx.corrupt(path, b"")),
    ("resume_checkpoint_is_a_folder", "checkpoint.h5", _made_a_folder),
])
cases(0, _damaged_resume_refused, [
    ("resume_checkpoint_symlink_to_dev_zero", "checkpoint.h5", _made_a_link_to_dev_zero, QUICK),
], timeout=QUICK + 10)
cases(0, _damaged_resume_refused, [
    ("resume_checkpoint_garbage_after_hdf5_signature", "checkpoint.h5",
     lambda ctx, path: ctx.corrupt(path, HDF5_SIGNATURE + os.urandom(4096))),
    ("resume_results_is_a_folder", "results.h5", _made_a_folder),
])


@case(0, "resume_folder_is_a_file")
def _(ctx):
    (ctx.work / "run").write_text("x\n")
    ctx.expect_resume_refused(ctx.work / "run")


@case(0, "resume_complete_run_without_checkpoint")
def _(ctx):
    run = ctx.copy_fixture("long_ref")
    (run / "checkpoint.h5").unlink()
    ctx.protect()
    ctx.expect(ctx.run(["run", "--resume", run], "resume of a complete run"), {0})


@case(0, "resume_complete_run_twice")
def _(ctx):
    run = ctx.copy_fixture("long_ref")
    ctx.protect()
    ctx.expect(ctx.run(["run", "--resume", run], "resume 1"), {0})
    ctx.expect(ctx.run(["run", "--resume", run], "resume 2"), {0})


@case(0, "resume_with_case_of_a_study_without_sweep")
def _(ctx):
    run = ctx.copy_fixture("long_interrupted")
    ctx.protect()
    ctx.expect(ctx.run(["run", "--resume", run, *long_study(), "--case", "x"], "resume --case"), {2})


@case(0, "resume_with_stale_temporaries")
def _(ctx):
    run = ctx.copy_fixture("long_interrupted")
    (run / ".checkpoint.h5.tmp.999999").write_bytes(b"junk")
    (run / ".results.xdmf.tmp.999999").write_bytes(b"junk")
    (run / ".results.h5.tmp.999999").write_bytes(b"junk")
    ctx.resume_to_reference(run)


def _signal_at(ctx, p, run, checkpoints, seed):
    """Waits for the run's `checkpoints`-th checkpoint plus a random 0-2 ms; the case ends (a
    failure) if the run ended first."""
    if not wait_checkpoints(p, run, checkpoints):
        ctx.abort("inconclusive: the run ended before its checkpoint %d (%s)" % (checkpoints, p.result.brief()))
    time.sleep(random.Random(seed).uniform(0.0, 0.002))


def _long_run_at_checkpoint(ctx, checkpoints, seed):
    """A fresh run of the long study (its reference made first) at the moment _signal_at picks:
    (its folder, its process)."""
    ctx.fixture("long_ref")
    run = ctx.work / "run"
    p = ctx.spawn(["run", *long_study(), "--out", run], "run")
    _signal_at(ctx, p, run, checkpoints, seed)
    return run, p


def _send_two(p, first, second):
    p.send(first)
    time.sleep(0.002)
    p.send(second)


def _sigkill_then_resume(ctx, checkpoints):
    run, p = _long_run_at_checkpoint(ctx, checkpoints, checkpoints)
    p.send(signal.SIGKILL)
    p.wait(10)
    results = run / "results.h5"
    if results.is_file():
        problem = h5_problem(results)
        if problem:
            ctx.fail("results.h5 after SIGKILL: %s" % problem)
            ctx.broken.add(str(results))
    if (run / "checkpoint.h5").is_file():
        ctx.resume_to_reference(run, what="resume after SIGKILL")
    else:
        r = ctx.run(["run", "--resume", run], "resume without a checkpoint")
        ctx.expect(r, {2})
        r2 = ctx.run(["run", *long_study(), "--out", run], "fresh run")
        if ctx.expect(r2, {0, 2}) and r2.code == 0 and ctx.check_complete(run):
            ctx.check_same_as(run, "long_ref", "the fresh run")


for _checkpoints in [0, 1, 3, 8, 15, 25, 40]:
    case(0, "sigkill_after_checkpoint_%02d_then_resume" % _checkpoints, timeout=90)(
        lambda ctx, n=_checkpoints: _sigkill_then_resume(ctx, n))


@case(0, "sigkill_during_resume_then_resume_again", timeout=90)
def _(ctx):
    run = ctx.copy_fixture("long_interrupted")
    p = ctx.spawn(["run", "--resume", run], "resume")
    _signal_at(ctx, p, run, 5, 1)
    p.send(signal.SIGKILL)
    p.wait(10)
    ctx.resume_to_reference(run, what="second resume")


def _stopped_then_resumed(ctx, checkpoints, seed, send, code, what):
    """A fresh run stopped by send(p) at its checkpoint `checkpoints` (_long_run_at_checkpoint) must
    exit `code`; a checkpoint it left resumes to the uninterrupted result."""
    run, p = _long_run_at_checkpoint(ctx, checkpoints, seed)
    send(p)
    r = p.wait(30)
    if ctx.expect(r, {code}, what) and (run / "checkpoint.h5").is_file():
        ctx.resume_to_reference(run)


def _sigterm_flood(p):
    for _ in range(30):
        p.send(signal.SIGTERM)
        time.sleep(0.001)


# (name, the checkpoint, the seed of the delay after it, the signals, the exit code, what that is)
cases(0, _stopped_then_resumed, [
    ("sigint_twice", 4, 2, lambda p: _send_two(p, signal.SIGINT, signal.SIGINT), 130, "run after two SIGINTs"),
    ("sigterm_flood", 4, 3, _sigterm_flood, 143, "run after 30 SIGTERMs"),
], timeout=90)


@case(0, "sigterm_then_sigkill_while_checkpointing", timeout=90)
def _(ctx):
    run, p = _long_run_at_checkpoint(ctx, 6, 4)
    _send_two(p, signal.SIGTERM, signal.SIGKILL)
    p.wait(30)
    if (run / "checkpoint.h5").is_file():
        ctx.resume_to_reference(run)


@case(0, "sigstop_sigcont_run_completes_bitwise", timeout=90)
def _(ctx):
    run, p = _long_run_at_checkpoint(ctx, 3, 5)
    p.send(signal.SIGSTOP)
    time.sleep(1.0)
    p.send(signal.SIGCONT)
    r = p.wait(60)
    if ctx.expect(r, {0}) and ctx.check_complete(run):
        ctx.check_same_as(run, "long_ref", "the stopped and continued run")


@case(0, "very_long_out_path")
def _(ctx):
    path = ctx.work
    for i in range(16):
        path = path / ("d%02d" % i + "x" * 240)
    r = ctx.run(["run", *short_study(), "--out", path], "run --out of %d characters" % len(str(path)))
    if ctx.expect(r, {0, 2}) and r.code == 0:
        ctx.check_complete(path)


@case(0, "out_component_of_256_characters")
def _(ctx):
    ctx.expect(ctx.run(["run", *short_study(), "--out", ctx.work / ("y" * 256)], "run --out NAME_MAX+1"), {2})


@case(0, "unicode_out_path")
def _(ctx):
    run = ctx.work / "r\u00e9sultats \u65e5\u672c\u8a9e \U0001F9EB"
    r = ctx.run(["run", *long_study(), "--out", run], "run --out unicode")
    if ctx.expect(r, {0}) and ctx.check_complete(run):
        ctx.check_same_as(run, "long_ref", "the unicode-path run")
        ctx.expect(ctx.run(["run", "--resume", run], "resume unicode"), {0})


@case(0, "unicode_study_path")
def _(ctx):
    study = ctx.work / "\u00e9tude \u7814\u7a76.toml"
    study.write_text('preset = "%s"\n[time]\nt_end = 2e-8\n' % (STUDIES / "demo_shear_drop2d.toml"))
    r = ctx.run(["run", study, "-q", "--out", ctx.work / "run"], "run unicode study")
    if ctx.expect(r, {0}):
        ctx.check_complete(ctx.work / "run")


@case(0, "out_with_spaces_quotes_and_dollar")
def _(ctx):
    run = ctx.work / "a b 'c' \"d\" $HOME `x`"
    r = ctx.run(["run", *short_study(), "--out", run], "run --out with shell characters")
    if ctx.expect(r, {0}):
        ctx.check_complete(run)
        ctx.expect(ctx.run(["run", "--resume", run], "resume"), {0})


@case(0, "out_dot_in_an_empty_folder")
def _(ctx):
    here = ctx.work / "here"
    here.mkdir()
    r = ctx.run(["run", *short_study(), "--out", "."], "run --out .", cwd=here)
    if ctx.expect(r, {0, 2}) and r.code == 0:
        ctx.check_complete(here)


def _sweep_jobs_refused(ctx, jobs):
    study = write_sweep(ctx, [("a", [])])
    ctx.expect(ctx.run(["run", study, "-j", jobs, "--out", ctx.work / "out"], "-j " + jobs, timeout=QUICK), {2})


cases(0, _sweep_jobs_refused, [
    ("sweep_jobs_zero", "0"),
    ("sweep_jobs_negative", "-1"),
    ("sweep_jobs_huge", "99999999999"),
    ("sweep_jobs_not_a_number", "1e3"),
])


@case(0, "params_density_1e308")
def _(ctx):
    r = ctx.run(["params", str(STUDIES / "droplet2d.toml"), "--set", "cell.density=1e308"], "params", timeout=QUICK)
    ctx.expect(r, {0, 2})


def _run_with_stdout(ctx, redirect):
    """A run of the long study that writes its progress (no -q) to stdout redirected by the shell
    as `redirect`: complete, or an I/O failure."""
    run = ctx.work / "run"
    study = [a for a in long_study() if a != "-q"]
    r = ctx.run(["run", *study, "--out", run], "run " + redirect, redirect=redirect)
    if ctx.expect(r, {0} | IO_CODES) and r.code == 0:
        ctx.check_complete(run)


cases(0, _run_with_stdout, [
    ("run_stdout_is_dev_full", ">/dev/full"),
    ("run_stdout_closed", ">&-"),
])


@case(0, "run_from_a_deleted_working_folder")
def _(ctx):
    gone = ctx.work / "gone"
    gone.mkdir()
    # no shell wrapper (a shell complains about the missing folder itself): prlimit sets the limits
    p = ctx.spawn([], "run in a deleted cwd", cwd=gone,
                  raw_argv=["prlimit", "--as=%d" % (AS_LIMIT_KIB * 1024), "--core=0", "--", ctx.probe.exe, "run",
                            *short_study(), "--out", "rel"])
    # the folder disappears while the program starts (a hostile race); then check nothing crashed
    try:
        gone.rmdir()
    except OSError:
        pass
    r = p.wait(30)
    ctx.expect(r, {0, 2} | IO_CODES)


@case(0, "fresh_run_into_folder_with_user_files")
def _(ctx):
    run = ctx.work / "run"
    run.mkdir()
    (run / "notes.txt").write_text("the user's notes\n")
    (run / "results.h5.bak").write_bytes(b"backup")
    ctx.protect()
    r = ctx.run(["run", *long_study(), "--out", run], "run")
    if ctx.expect(r, {0, 2}) and r.code == 0:
        ctx.check_complete(run)


@case(0, "results_xdmf_is_a_folder_in_a_fresh_folder")
def _(ctx):
    run = ctx.work / "run"
    (run / "results.xdmf").mkdir(parents=True)
    ctx.protect()
    ctx.allow_change("run/*")
    r = ctx.run(["run", *long_study(), "--out", run], "run")
    ctx.expect(r, {2} | IO_CODES)


@case(0, "many_snapshot_times", timeout=90)
def _(ctx):
    times = ", ".join("%.6g" % (LONG_T_END * (i + 0.5) / 500) for i in range(500))
    study = ctx.work / "s.toml"
    study.write_text('preset = "%s"\n[output]\nsnapshot_times = [%s]\n' % (STUDIES / "droplet2d.toml", times))
    run = ctx.work / "run"
    r = ctx.run(["run", study, "-q", *sets(*LONG_SETS), "--out", run], "run with 500 snapshot times", timeout=60)
    if ctx.expect(r, {0, 2}) and r.code == 0:
        ctx.check_complete(run)


@case(0, "ten_thousand_set_options")
def _(ctx):
    args = ["params", str(STUDIES / "demo_shear_drop2d.toml")]
    for i in range(10000):
        args += ["--set", "cell.viscosity=%g" % (0.01 + i * 1e-9)]
    r = ctx.run(args, "params with 10000 --set", timeout=30)
    ctx.expect(r, {0, 2})


@case(0, "huge_study_file_of_comments", timeout=60)
def _(ctx):
    path = ctx.work / "s.toml"
    with open(path, "w") as f:
        f.write('preset = "%s"\n' % (STUDIES / "demo_shear_drop2d.toml"))
        line = "# " + "x" * 98 + "\n"
        for _ in range(300000):
            f.write(line)
    r = ctx.run(["params", path], "params 30 MB study", timeout=40)
    ctx.expect(r, {0, 2})


@case(0, "run_with_overwrite_into_missing_folder")
def _(ctx):
    run = ctx.work / "run"
    r = ctx.run(["run", *long_study(), "--out", run, "--overwrite"], "run --overwrite into a new folder")
    ctx.flag_understood(r, "--overwrite")
    if ctx.expect(r, {0}) and ctx.check_complete(run):
        ctx.check_same_as(run, "long_ref", "the run")


@case(0, "overwrite_with_resume_is_refused_or_ignored")
def _(ctx):
    ctx.require_option("run", "--overwrite")
    run = ctx.copy_fixture("long_interrupted")
    ctx.protect()
    r = ctx.run(["run", "--resume", run, "--overwrite"], "resume --overwrite")
    if ctx.expect(r, {0, 2}) and r.code == 0:
        ctx.protected = None
        if ctx.check_complete(run):
            ctx.check_same_as(run, "long_ref")


@case(0, "failed_run_resume")
def _(ctx):
    run = ctx.copy_fixture("long_failed")
    ctx.protect()
    r = ctx.run(["run", "--resume", run], "resume of a failed run")
    ctx.expect(r, {0, 2, 4})
    if r.code == 4:
        ctx.protected = None  # it ran again from the checkpoint and failed again: a new record
    if r.code == 0:
        ctx.fail("resume of a failed run reported success")


@case(0, "interrupted_run_fresh_rerun_without_overwrite", timeout=60)
def _(ctx):
    _fresh_run_into(ctx, "long_interrupted", "fresh run into an interrupted folder")


# ----------------------------------------------------------------------------------------------
# driver


class Probe:
    def __init__(self, exe, keep):
        self.exe = os.path.abspath(exe)
        self.keep = keep
        self.root = Path(tempfile.mkdtemp(prefix="hostile-probe-", dir="/tmp"))
        os.chmod(self.root, 0o755)
        env = dict(os.environ)
        if _ORIGINAL_LOCKING is None:
            env.pop("HDF5_USE_FILE_LOCKING", None)
        else:
            env["HDF5_USE_FILE_LOCKING"] = _ORIGINAL_LOCKING
        env["OMP_NUM_THREADS"] = "1"
        env["OMP_WAIT_POLICY"] = "passive"
        self.env = env
        self.long_seconds = 0.5
        self.race_seconds = 5.0
        self.exe_nobody = self._exe_for_nobody()
        self.fixtures = Fixtures(self)
        self.help_texts = {}
        self.help_lock = threading.Lock()

    def offers(self, command, option):
        with self.help_lock:
            if command not in self.help_texts:
                try:
                    text = subprocess.run([self.exe, command, "--help"], capture_output=True, timeout=20,
                                          env=self.env).stdout.decode(errors="replace")
                except (OSError, subprocess.TimeoutExpired):
                    text = ""
                self.help_texts[command] = text
        return option in self.help_texts[command]

    def _exe_for_nobody(self):
        """The executable if user nobody can run it, else a copy under the probe's folder."""
        path = Path(self.exe)
        ok = all(os.stat(p).st_mode & 0o001 for p in [path] + list(path.parents))
        if ok:
            return self.exe
        copy = self.root / "_bin" / path.name
        copy.parent.mkdir()
        os.chmod(copy.parent, 0o755)
        shutil.copy2(self.exe, copy)
        os.chmod(copy, 0o755)
        return str(copy)

    def run_case(self, the_case):
        ctx = Ctx(self, the_case)
        start = time.monotonic()
        try:
            the_case.fn(ctx)
        except CaseAbort:
            pass
        except Exception as e:  # noqa: BLE001  (a probe bug is reported, not hidden)
            ctx.fail("probe error: %s: %s" % (type(e).__name__, short(str(e), 200)))
            traceback.print_exc(file=sys.stderr)
        try:
            ctx.failures += generic_checks(ctx)
        except Exception as e:  # noqa: BLE001
            ctx.fail("probe error in the generic checks: %s: %s" % (type(e).__name__, e))
        elapsed = time.monotonic() - start
        if not self.keep:
            restore_permissions(ctx.root)
            shutil.rmtree(ctx.root, ignore_errors=True)
        return ctx, elapsed


def restore_permissions(root):
    for dirpath, dirnames, filenames in os.walk(root):
        for name in dirnames:
            try:
                os.chmod(os.path.join(dirpath, name), 0o755)
            except OSError:
                pass


def class_label(cls):
    return "class %d" % cls if cls else "beyond the list"


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--exe", required=True, help="the cellspread executable to probe")
    parser.add_argument("--only", default="", help="run the cases whose name contains SUBSTRING")
    parser.add_argument("--jobs", type=int, default=1, help="cases at once (default 1)")
    parser.add_argument("--keep", action="store_true", help="keep every case's folder")
    parser.add_argument("--list", action="store_true", help="list the cases and exit")
    arguments = parser.parse_args()
    selected = [c for c in CASES if arguments.only in c.name]
    if arguments.list:
        for c in selected:
            print(c.name)
        print("%d cases" % len(selected))
        return 0
    if not os.access(arguments.exe, os.X_OK):
        print("hostile_probe: %s: not an executable" % arguments.exe, file=sys.stderr)
        return 2
    probe = Probe(arguments.exe, arguments.keep)
    print("hostile_probe: %d cases against %s (folders under %s)" % (len(selected), probe.exe, probe.root), flush=True)
    started = time.monotonic()
    outcomes = []
    lock = threading.Lock()

    def one(the_case):
        ctx, elapsed = probe.run_case(the_case)
        with lock:
            if ctx.failures:
                print("FAIL %s: %s [%.1f s]%s" % (the_case.name, "; ".join(ctx.failures),
                                                  elapsed, (" (" + "; ".join(ctx.details) + ")") if ctx.details else ""),
                      flush=True)
            else:
                print("PASS %s [%.1f s]%s" % (the_case.name, elapsed,
                                             (" (" + "; ".join(ctx.details) + ")") if ctx.details else ""), flush=True)
            outcomes.append((the_case, ctx.failures))

    try:
        if arguments.jobs <= 1:
            for c in selected:
                one(c)
        else:
            with concurrent.futures.ThreadPoolExecutor(max_workers=arguments.jobs) as pool:
                list(pool.map(one, selected))
    finally:
        if not arguments.keep:
            restore_permissions(probe.root)
            shutil.rmtree(probe.root, ignore_errors=True)

    failed = [(c, f) for c, f in outcomes if f]
    print()
    print("hostile_probe: %d cases, %d passed, %d failed, %.0f s" % (len(outcomes), len(outcomes) - len(failed),
                                                                      len(failed), time.monotonic() - started))
    by_class = {}
    for c, _ in outcomes:
        by_class.setdefault(c.cls, [0, 0])[0] += 1
    for c, _ in failed:
        by_class[c.cls][1] += 1
    for cls in sorted(by_class, key=lambda k: (k == 0, k)):
        total, bad = by_class[cls]
        print("  %-16s %3d cases, %3d failed" % (class_label(cls), total, bad))
    if failed:
        print("\nfailing cases by class:")
        current = None
        for c, f in sorted(failed, key=lambda item: (item[0].cls == 0, item[0].cls, item[0].name)):
            if c.cls != current:
                current = c.cls
                print("  %s:" % class_label(c.cls))
            print("    %s: %s" % (c.name, short(f[0], 220)))
    return 0 if not failed else 1


if __name__ == "__main__":
    sys.exit(main())
