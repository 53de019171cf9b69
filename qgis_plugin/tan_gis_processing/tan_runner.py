"""Find and run the ``tan`` executable of the toolkit's own environment.

Only the standard library and ``qgis.core`` are used here: the toolkit's dependencies (GDAL,
GEOS and PROJ bound through PyPI wheels, numpy 2) must never be loaded into QGIS's Python, so
the toolkit runs as a separate process, like the GRASS, SAGA and OTB providers do it.

The process is started with an argument list (never a shell), in its own process group and with
its own temporary folder; ``--progress json`` makes it write JSON lines on stderr that are
forwarded to the Processing feedback. Cancel terminates the whole process group.
"""

from __future__ import annotations

import json
import os
import queue
import re
import shutil
import signal
import subprocess
import threading
import time
from dataclasses import dataclass, field

from qgis.core import QgsProcessingException, QgsProcessingFeedback, QgsSettings

SETTING_EXECUTABLE = "TAN_EXECUTABLE"
"""Name of the provider setting (Processing → Options → Providers → tan_gis) and environment variable."""

SETTINGS_KEY = f"Processing/Configuration/{SETTING_EXECUTABLE}"
"""Where Processing stores the provider setting in QgsSettings."""

MIN_VERSION = (0, 1, 0)
"""Oldest ``tan`` whose CLI contract (``--progress json``, the commands) this plugin speaks."""

INSTALL_HINT = (
    "Install the toolkit in its own environment, outside QGIS's Python: "
    "python3 -m venv ~/.tan_gis && ~/.tan_gis/bin/pip install /path/to/tan_gis "
    "(or 'make .venv/.tan_gis-installed' in a clone), then set Processing → Options → Providers → "
    "tan_gis → 'tan executable' to ~/.tan_gis/bin/tan, or set the TAN_EXECUTABLE environment variable."
)

_VERSION_CACHE: dict[tuple[str, float], tuple[int, ...]] = {}


@dataclass(frozen=True)
class TanRun:
    """What one finished ``tan`` process left behind.

    Attributes
    ----------
    argv : list of str
        The argument list that was run (executable first).
    stdout : str
        Everything the command printed on stdout (its report, or JSON with ``--json``).
    returncode : int
        Exit status (0 on success; runs that failed raise instead of returning).
    messages : list of str
        Non-JSON lines the command wrote on stderr (warnings).
    """

    argv: list[str]
    stdout: str
    returncode: int
    messages: list[str] = field(default_factory=list)

    def json(self) -> object:
        """The last line of stdout parsed as JSON (for commands run with ``--json``)."""
        text = self.stdout.strip()
        if not text:
            raise QgsProcessingException(f"{_command(self.argv)} printed nothing; expected JSON")
        try:
            return json.loads(text)
        except ValueError:
            try:
                return json.loads(text.splitlines()[-1])
            except ValueError as e:
                raise QgsProcessingException(
                    f"{_command(self.argv)} printed something that is not JSON: {text[:200]!r}"
                ) from e


def _command(argv: list[str]) -> str:
    """``tan <command> [<sub-command>]`` of an argv, for messages."""
    args = argv[3:] if argv[1:3] == ["--progress", "json"] else argv[1:]
    words = []
    for a in args[:2]:
        if not re.fullmatch(r"[a-z][a-z-]*", a):
            break
        words.append(a)
    return " ".join(["tan", *words])


def configured_executable() -> str:
    """The ``tan`` executable: provider setting, then ``TAN_EXECUTABLE``, then ``PATH``.

    Returns
    -------
    str
        Absolute path of an executable file.

    Raises
    ------
    QgsProcessingException
        When none is found, or a configured path is not an executable file; the message says
        where it looked and how to install the toolkit.
    """
    tried = []
    setting = str(QgsSettings().value(SETTINGS_KEY, "") or "").strip()
    if setting:
        if os.path.isfile(setting) and os.access(setting, os.X_OK):
            return os.path.abspath(setting)
        raise QgsProcessingException(
            f"the provider setting 'tan executable' is {setting!r}, which is not an executable file. {INSTALL_HINT}"
        )
    tried.append("the provider setting (empty)")
    env = os.environ.get(SETTING_EXECUTABLE, "").strip()
    if env:
        if os.path.isfile(env) and os.access(env, os.X_OK):
            return os.path.abspath(env)
        raise QgsProcessingException(
            f"TAN_EXECUTABLE is {env!r}, which is not an executable file. {INSTALL_HINT}"
        )
    tried.append("TAN_EXECUTABLE (unset)")
    found = shutil.which("tan")
    if found:
        return found
    tried.append("PATH")
    raise QgsProcessingException(
        f"the tan executable was not found (tried {', '.join(tried)}). {INSTALL_HINT}"
    )


def tan_version(executable: str) -> tuple[int, ...]:
    """Version of a ``tan`` executable as a tuple of ints (cached by path and modification time).

    Raises
    ------
    QgsProcessingException
        When it does not run, does not report a version, or is older than :data:`MIN_VERSION`.
    """
    key = (executable, os.path.getmtime(executable))
    if key in _VERSION_CACHE:
        return _VERSION_CACHE[key]
    try:
        proc = subprocess.run(
            [executable, "--version"],
            capture_output=True,
            text=True,
            timeout=60,
            check=False,
            stdin=subprocess.DEVNULL,
        )
    except (OSError, subprocess.TimeoutExpired) as e:
        raise QgsProcessingException(f"{executable} --version failed: {e}. {INSTALL_HINT}") from e
    match = re.search(r"version\s+(\d+)\.(\d+)\.(\d+)", proc.stdout)
    if proc.returncode != 0 or not match:
        raise QgsProcessingException(
            f"{executable} is not the tan_gis command line ('--version' said {(proc.stdout + proc.stderr).strip()[:200]!r}). {INSTALL_HINT}"
        )
    version = tuple(int(g) for g in match.groups())
    if version < MIN_VERSION:
        need = ".".join(map(str, MIN_VERSION))
        raise QgsProcessingException(
            f"{executable} is tan {'.'.join(map(str, version))}; this plugin needs {need} or newer. {INSTALL_HINT}"
        )
    _VERSION_CACHE[key] = version
    return version


def checked_executable() -> str:
    """:func:`configured_executable`, verified by :func:`tan_version`."""
    exe = configured_executable()
    tan_version(exe)
    return exe


def _reader(stream, q: queue.Queue, tag: str) -> None:  # type: ignore[no-untyped-def]
    for line in iter(stream.readline, ""):
        q.put((tag, line))
    q.put((tag, None))


def _kill_group(proc: subprocess.Popen) -> None:  # type: ignore[type-arg]
    """Terminate the process and its children (its own process group), then kill what is left."""
    if os.name == "posix":
        try:
            os.killpg(proc.pid, signal.SIGTERM)
        except ProcessLookupError:
            return
        try:
            proc.wait(timeout=5)
        except subprocess.TimeoutExpired:
            pass
        try:  # children (rendering workers) may outlive the parent: kill the group
            os.killpg(proc.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
    else:  # pragma: no cover - Windows
        subprocess.run(["taskkill", "/F", "/T", "/PID", str(proc.pid)], capture_output=True, check=False)
    proc.wait()


def run_tan(
    args: list[str],
    feedback: QgsProcessingFeedback | None,
    *,
    workdir: str,
    executable: str | None = None,
    ok_codes: tuple[int, ...] = (0,),
) -> TanRun:
    """Run ``tan --progress json ARGS`` and forward its progress to ``feedback``.

    Parameters
    ----------
    args : list of str
        Arguments after ``tan --progress json`` (command, options, paths). Passed as a list to
        the operating system: nothing is interpreted by a shell.
    feedback : QgsProcessingFeedback or None
        Receives ``setProgress`` (0–100 per stage), ``setProgressText`` ("stage: message"),
        the command line and the command's report; its cancel request stops the process.
    workdir : str
        Private folder of this run: the process's working directory and ``TMPDIR``.
    executable : str, optional
        ``tan`` to run (default: :func:`checked_executable`).
    ok_codes : tuple of int
        Exit statuses that are answers, not failures (``tan motion`` exits 1 for "no motion").

    Returns
    -------
    TanRun

    Raises
    ------
    QgsProcessingException
        On a non-zero exit (with the CLI's own one-line error message) or on cancel (after the
        process group has been terminated).
    """
    exe = executable or checked_executable()
    argv = [exe, "--progress", "json", *[str(a) for a in args]]
    tmp = os.path.join(workdir, "tmp")
    os.makedirs(tmp, exist_ok=True)
    env = dict(os.environ)
    env.update({"TMPDIR": tmp, "TMP": tmp, "TEMP": tmp, "PYTHONIOENCODING": "utf-8", "PYTHONUNBUFFERED": "1"})
    for var in ("PYTHONPATH", "PYTHONHOME"):  # QGIS's own Python must not leak into the toolkit's
        env.pop(var, None)
    if feedback is not None:
        feedback.pushCommandInfo(" ".join(_quote(a) for a in argv))
    kwargs: dict[str, object] = {}
    if os.name == "posix":
        kwargs["start_new_session"] = True
    else:  # pragma: no cover - Windows
        kwargs["creationflags"] = subprocess.CREATE_NEW_PROCESS_GROUP  # type: ignore[attr-defined]
    try:
        proc = subprocess.Popen(
            argv,
            stdin=subprocess.DEVNULL,
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
            encoding="utf-8",
            errors="replace",
            cwd=workdir,
            env=env,
            **kwargs,  # type: ignore[arg-type]
        )
    except OSError as e:
        raise QgsProcessingException(f"could not start {exe}: {e}. {INSTALL_HINT}") from e
    if feedback is not None:
        feedback.pushDebugInfo(f"tan pid {proc.pid}")
    q: queue.Queue = queue.Queue()
    threads = [
        threading.Thread(target=_reader, args=(proc.stdout, q, "out"), daemon=True),
        threading.Thread(target=_reader, args=(proc.stderr, q, "err"), daemon=True),
    ]
    for t in threads:
        t.start()
    out_lines: list[str] = []
    messages: list[str] = []
    errors: list[str] = []
    try:
        open_streams = 2
        while open_streams:
            if feedback is not None and feedback.isCanceled():
                _kill_group(proc)
                raise QgsProcessingException(f"{_command(argv)} cancelled; the process was terminated")
            try:
                tag, line = q.get(timeout=0.1)
            except queue.Empty:
                continue
            if line is None:
                open_streams -= 1
            elif tag == "out":
                out_lines.append(line)
                if feedback is not None and line.strip():
                    feedback.pushConsoleInfo(line.rstrip("\n"))
            else:
                _stderr_line(line, feedback, messages, errors)
        while proc.poll() is None:
            if feedback is not None and feedback.isCanceled():
                _kill_group(proc)
                raise QgsProcessingException(f"{_command(argv)} cancelled; the process was terminated")
            time.sleep(0.05)
    finally:
        if proc.poll() is None:  # an exception in QGIS code while tan runs: do not leave it behind
            _kill_group(proc)
        for t in threads:
            t.join(timeout=5)
        for stream in (proc.stdout, proc.stderr):
            if stream is not None:
                stream.close()
    code = proc.returncode
    if code not in ok_codes:
        detail = errors[-1] if errors else (messages[-1] if messages else f"exit status {code}")
        raise QgsProcessingException(f"{_command(argv)} failed: {detail}")
    return TanRun(argv=argv, stdout="".join(out_lines), returncode=code, messages=messages)


def _stderr_line(
    line: str, feedback: QgsProcessingFeedback | None, messages: list[str], errors: list[str]
) -> None:
    text = line.strip()
    if not text:
        return
    record = None
    if text.startswith("{"):
        try:
            record = json.loads(text)
        except ValueError:
            record = None
    if not isinstance(record, dict):
        messages.append(text)
        if feedback is not None:
            feedback.pushWarning(text) if "warning" in text.lower() else feedback.pushInfo(text)
        return
    if "error" in record:
        errors.append(str(record["error"]))
        if feedback is not None:
            feedback.reportError(str(record["error"]))
        return
    if feedback is None:
        return
    try:
        fraction = float(record.get("fraction", 0.0))
    except (TypeError, ValueError):
        fraction = 0.0
    feedback.setProgress(max(0.0, min(100.0, 100.0 * fraction)))
    stage, message = record.get("stage", ""), record.get("message", "")
    feedback.setProgressText(f"{stage}: {message}" if message else str(stage))


def _quote(arg: str) -> str:
    """Quote an argument for display only (the process never sees a shell)."""
    return arg if re.fullmatch(r"[\w./:=,+-]+", arg) else "'" + arg.replace("'", "'\\''") + "'"
