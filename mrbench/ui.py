"""Browse and share the MLflow store: the logic behind `make ui` and `make server`.

Both start MLflow's own server (`mlflow ui` / `mlflow server`) and wait until it answers, then
print the URL that opens the mrbench experiment's *runs* view: in MLflow 3.x an experiment's
default page is a traces overview with no runs, and metric/param columns start hidden, so the
bare server URL alone leaves a researcher looking at an empty page.

- `ui`: read the results, on the project's store, loopback only, one worker (about 10 s to
  start on 2 cores where MLflow's default 4 workers take ~30 s).
- `server`: one tracking server that many workers (joblib processes, SLURM jobs) write to via
  `MLFLOW_TRACKING_URI=http://HOST:PORT`, with an explicit artifacts destination that it
  serves (`--serve-artifacts`), on SQLite or any SQLAlchemy URI (PostgreSQL, MySQL).

Usable from Python (tests start a server with `start(...)` and stop it with `Server.stop`).
"""
from __future__ import annotations

import argparse
import errno
import os
import shlex
import signal
import socket
import subprocess
import sys
import time
import urllib.error
import urllib.parse
import urllib.request
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO, Sequence

from mrbench import tracking

DEFAULT_PORT = 5000
DEFAULT_HOST = "127.0.0.1"
DEFAULT_EXPERIMENT = "mrbench"
LOOPBACK = {"127.0.0.1", "localhost", "::1"}
FILTER_EXAMPLES = (
    "params.model = 'gan' and params.labeled_pct = '4'",
    "tags.table = '1'",
    "tags.`mrbench.run_kind` = 'grid_point' and params.modality = 'force_temperature'",
)


class UIError(RuntimeError):
    """The server could not be started or did not answer; the message says what to do."""


def store_uris(store: str | None = None, artifacts: str | None = None) -> tuple[str, str]:
    """The backend store URI and the artifacts destination: the given ones, else the
    project's embedded store (`mlruns/mlflow.db`, artifacts in `mlruns/artifacts`)."""
    default_store, default_artifacts = tracking.default_store()
    store = store or default_store
    artifacts = artifacts or default_artifacts
    if store.startswith("sqlite:///"):
        Path(store[len("sqlite:///"):]).parent.mkdir(parents=True, exist_ok=True)
    if "://" not in artifacts:  # a plain folder: absolute file URI, so workers elsewhere agree
        artifacts = Path(artifacts).resolve().as_uri()
    if artifacts.startswith("file://"):
        Path(urllib.parse.urlparse(artifacts).path).mkdir(parents=True, exist_ok=True)
    return store, artifacts


def redact(uri: str) -> str:
    """The URI with its password hidden, for printing."""
    parts = urllib.parse.urlsplit(uri)
    if parts.password is None:
        return uri
    netloc = parts.netloc.replace(f":{parts.password}@", ":***@", 1)
    return urllib.parse.urlunsplit(parts._replace(netloc=netloc))


def check_driver(store: str) -> None:
    """A PostgreSQL store needs its driver in this venv; say so before a slow failed start."""
    scheme = store.split("://", 1)[0]
    if scheme in ("postgresql", "postgresql+psycopg2", "postgres"):
        try:
            import psycopg2  # noqa: F401
        except ImportError:
            raise UIError(f"STORE={redact(store)} is PostgreSQL but its driver is missing: "
                          f"{Path(sys.executable).parent / 'pip'} install psycopg2-binary") from None


def default_workers(kind: str, store: str) -> int | None:
    """One worker for browsing and for SQLite (which serialises writes anyway, and one
    worker starts 4x faster); MLflow's own default for a real database server."""
    if kind == "ui" or store.startswith("sqlite:"):
        return 1
    return None


def host_name() -> str:
    """This machine's name as other nodes would use it (FQDN when it is a real one)."""
    fqdn = socket.getfqdn()
    return fqdn if "." in fqdn and not fqdn.startswith("localhost") else socket.gethostname()


def allowed_hosts(host: str, port: int) -> str | None:
    """Host headers to accept when binding beyond loopback: MLflow's defaults (localhost,
    private IPs) plus this machine's names, so `http://<hostname>:PORT` works from other
    nodes. None on loopback or when MLFLOW_SERVER_ALLOWED_HOSTS is set (MLflow reads it)."""
    if host in LOOPBACK or os.environ.get("MLFLOW_SERVER_ALLOWED_HOSTS"):
        return None
    from mlflow.server.security_utils import get_default_allowed_hosts

    names = {socket.gethostname(), socket.getfqdn()} - {""}
    extra = [f"{n}{suffix}" for n in sorted(names) for suffix in ("", f":{port}")]
    return ",".join(get_default_allowed_hosts() + extra)


def mlflow_command(kind: str = "ui", *, store: str | None = None, artifacts: str | None = None,
                   host: str = DEFAULT_HOST, port: int = DEFAULT_PORT, workers: int | None = None,
                   extra: Sequence[str] = ()) -> list[str]:
    """The `mlflow ui|server` command line (MLflow's CLI from this interpreter's venv)."""
    if kind not in ("ui", "server"):
        raise ValueError(f"kind must be 'ui' or 'server', not {kind!r}")
    store, artifacts = store_uris(store, artifacts)
    workers = workers if workers is not None else default_workers(kind, store)
    cmd = [sys.executable, "-m", "mlflow", kind, "--backend-store-uri", store,
           "--serve-artifacts", "--artifacts-destination", artifacts,
           "--host", host, "--port", str(port),
           # One access-log line per request (every log_batch of every worker, every UI
           # poll) would bury the URL printed for the researcher; errors are still logged.
           "--uvicorn-opts", "--no-access-log"]
    if workers:
        cmd += ["--workers", str(workers)]
    hosts = allowed_hosts(host, port)
    if hosts:
        cmd += ["--allowed-hosts", hosts]
    return cmd + list(extra)


def local_url(host: str, port: int) -> str:
    """Where this machine reaches the server (a wildcard bind is reached on loopback)."""
    if host in ("0.0.0.0", "::", ""):
        host = DEFAULT_HOST
    if ":" in host:
        host = f"[{host}]"
    return f"http://{host}:{port}"


def runs_url(base_url: str, experiment_id: str | None, *, search: str | None = None,
             order_by: str | None = None, ascending: bool = False) -> str:
    """The experiment's runs view (not its traces overview); optional filter and sort are
    MLflow's own URL state (`searchFilter`, `orderByKey`, `orderByAsc`)."""
    if experiment_id is None:
        return f"{base_url}/#/experiments"
    query = {"workflowType": "machine_learning"}
    if search:
        query["searchFilter"] = search
    if order_by:
        query["orderByKey"] = order_by
        query["orderByAsc"] = "true" if ascending else "false"
    return (f"{base_url}/#/experiments/{experiment_id}/runs?"
            + urllib.parse.urlencode(query, quote_via=urllib.parse.quote))


def check_port_free(host: str, port: int, make_target: str = "ui") -> None:
    """Fail early, naming the port and the fix, instead of a uvicorn traceback."""
    family = socket.AF_INET6 if ":" in host else socket.AF_INET
    with socket.socket(family, socket.SOCK_STREAM) as s:
        # As uvicorn binds: a port only in TIME_WAIT (a server just stopped) is free.
        s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            s.bind((host, port))
        except OSError as exc:
            if exc.errno in (errno.EADDRINUSE, errno.EACCES):
                raise UIError(
                    f"port {port} on {host} is already in use (another MLflow server? see "
                    f"`ss -ltnp | grep :{port}`); pick a free one, e.g. `make {make_target} "
                    f"PORT={port + 1}`") from None
            raise UIError(f"cannot bind {host}:{port}: {exc}") from None


def free_port(host: str = DEFAULT_HOST) -> int:
    """A port the OS reports free on `host` (for tests and PORT=0)."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind((host, 0))
        return s.getsockname()[1]


@dataclass
class Server:
    """A running MLflow server in its own process group, so `stop` ends its workers too."""

    process: subprocess.Popen
    url: str
    command: list[str]
    log_path: Path | None = None
    experiment_id: str | None = None
    experiment_name: str = DEFAULT_EXPERIMENT
    _log: IO | None = field(default=None, repr=False)

    def runs_url(self, **kwargs) -> str:
        return runs_url(self.url, self.experiment_id, **kwargs)

    def log_tail(self, n: int = 30) -> str:
        if not self.log_path or not self.log_path.exists():
            return ""
        return "\n".join(self.log_path.read_text(errors="replace").splitlines()[-n:])

    def stop(self, timeout: float = 10.0) -> None:
        """SIGTERM the whole group, SIGKILL what is left after `timeout`; safe to repeat."""
        try:
            pgid = os.getpgid(self.process.pid)
        except ProcessLookupError:
            pgid = None
        if pgid is not None and self.process.poll() is None:
            _signal_group(pgid, signal.SIGTERM)
            try:
                self.process.wait(timeout)
            except subprocess.TimeoutExpired:
                pass
        if pgid is not None:
            _signal_group(pgid, signal.SIGKILL)  # uvicorn workers may outlive their parent
        try:
            self.process.wait(timeout)
        except subprocess.TimeoutExpired:
            pass
        if self._log is not None:
            self._log.close()
            self._log = None

    def __enter__(self) -> "Server":
        return self

    def __exit__(self, *exc) -> None:
        self.stop()


def _signal_group(pgid: int, sig: int) -> None:
    try:
        os.killpg(pgid, sig)
    except (ProcessLookupError, PermissionError):
        pass


def wait_until_ready(server: Server, timeout: float = 120.0) -> None:
    """Poll MLflow's /health until it answers OK; fail fast if the process dies."""
    deadline = time.monotonic() + timeout
    last = ""
    while time.monotonic() < deadline:
        if server.process.poll() is not None:
            raise UIError(f"mlflow exited with code {server.process.returncode} before answering"
                          f"\n  command: {shlex.join(redact(a) for a in server.command)}"
                          + (f"\n  log ({server.log_path}):\n{server.log_tail()}" if server.log_path else ""))
        try:
            with urllib.request.urlopen(f"{server.url}/health", timeout=2) as resp:
                if resp.status == 200:
                    return
                last = f"HTTP {resp.status}"
        except (urllib.error.URLError, ConnectionError, TimeoutError, OSError) as exc:
            last = str(exc)
        time.sleep(0.3)
    raise UIError(f"mlflow did not answer {server.url}/health within {timeout:.0f} s (last: {last})"
                  + (f"\n  log ({server.log_path}):\n{server.log_tail()}" if server.log_path else ""))


def find_experiment(tracking_uri: str, name: str = DEFAULT_EXPERIMENT, create: bool = False) -> str | None:
    """The experiment's id through the server; created there (artifacts proxied by the
    server) when `create`, as the grid's StoreCallback would."""
    from mlflow.tracking import MlflowClient

    c = MlflowClient(tracking_uri=tracking_uri)
    exp = c.get_experiment_by_name(name)
    if exp is not None:
        return exp.experiment_id
    return c.create_experiment(name) if create else None


def start(kind: str = "server", *, store: str | None = None, artifacts: str | None = None,
          host: str = DEFAULT_HOST, port: int = DEFAULT_PORT, workers: int | None = None,
          experiment: str = DEFAULT_EXPERIMENT, log_path: str | Path | None = None,
          timeout: float = 120.0, extra: Sequence[str] = ()) -> Server:
    """Start `mlflow ui|server`, wait until it answers, look up (server: create) the
    experiment, and return the running `Server`. Output goes to `log_path` if given."""
    if port == 0:
        port = free_port(DEFAULT_HOST if host in ("0.0.0.0", "::") else host)
    check_port_free(host, port, kind)
    check_driver(store_uris(store, artifacts)[0])
    cmd = mlflow_command(kind, store=store, artifacts=artifacts, host=host, port=port,
                         workers=workers, extra=extra)
    log = open(log_path, "ab") if log_path else None
    env = dict(os.environ)
    env.pop("MLFLOW_TRACKING_URI", None)  # the server's store is --backend-store-uri, not a client URI
    # MLflow 3's job runner (GenAI scorers) adds ~9 processes and seconds of start-up on
    # 2 cores; mrbench never uses it. Set the variable to true to keep it.
    env.setdefault("MLFLOW_SERVER_ENABLE_JOB_EXECUTION", "false")
    proc = subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT if log else None,
                            stdin=subprocess.DEVNULL, start_new_session=True, env=env)
    server = Server(proc, local_url(host, port), cmd, Path(log_path) if log_path else None,
                    experiment_name=experiment, _log=log)
    try:
        wait_until_ready(server, timeout)
        server.experiment_id = find_experiment(server.url, experiment, create=(kind == "server"))
    except BaseException:
        server.stop()
        raise
    return server


def hint(server: Server, kind: str = "ui") -> str:
    """What to print once the server answers: the runs view, how to show the columns that
    start hidden, filters that work, and (server) how workers point at it."""
    name = server.experiment_name
    if server.experiment_id is None:
        lines = [f"MLflow {kind} at {server.url} (store has no '{name}' experiment yet).",
                 f"  Experiments: {runs_url(server.url, None)}",
                 f"  Run a grid point (e.g. `python -m mrbench profile=smoke model=svm`), "
                 f"then restart `make {kind}` for the runs-view link."]
    else:
        best = server.runs_url(order_by="metrics.`accuracy_mean`")
        lines = [
            f"MLflow {kind}: runs of experiment '{name}' (id {server.experiment_id}):",
            f"  {server.runs_url()}",
            f"  best mean accuracy first: {best}",
            "Metric and param columns start hidden: click 'Columns' above the table and tick",
            "  Metrics > accuracy_mean (and accuracy_std) and Parameters > labeled_pct, model,",
            "  modality, protocol (choosing accuracy_mean under 'Sort' also adds its column).",
            "Filter (the search box above the table), e.g.:",
            *[f"  {f}" for f in FILTER_EXAMPLES],
            "Each grid point is a parent run; expand it for its per-fold runs.",
        ]
    if kind == "server":
        host = server.command[server.command.index("--host") + 1]
        reach = server.url if host in LOOPBACK else f"http://{host_name()}:{server.url.rsplit(':', 1)[1]}"
        lines += ["Workers log here with:",
                  f"  export MLFLOW_TRACKING_URI={reach}",
                  "  python -m mrbench -m hydra/launcher=joblib hydra.launcher.n_jobs=2 +experiment=table1"]
    lines.append("Ctrl-C stops the server.")
    return "\n".join(lines)


def _interrupt(signum, frame):
    raise KeyboardInterrupt


def main(argv: Sequence[str] | None = None) -> int:
    """`python -m mrbench.ui ui|server [--port N] [--store URI] [--artifacts URI]`."""
    p = argparse.ArgumentParser(prog="python -m mrbench.ui", description=__doc__.split("\n\n")[0])
    p.add_argument("kind", choices=("ui", "server"))
    p.add_argument("--port", type=int, default=DEFAULT_PORT, help="0: any free port")
    p.add_argument("--host", default=DEFAULT_HOST,
                   help="interface to bind (server: 0.0.0.0 for workers on other machines)")
    p.add_argument("--store", default=None, help="SQLAlchemy URI (default: the project's SQLite store)")
    p.add_argument("--artifacts", default=None, help="artifacts destination (default: mlruns/artifacts)")
    p.add_argument("--workers", type=int, default=None, help="uvicorn workers (default: 1 on SQLite)")
    p.add_argument("--experiment", default=DEFAULT_EXPERIMENT)
    p.add_argument("--timeout", type=float, default=180.0, help="seconds to wait for the server")
    args = p.parse_args(argv)
    if args.kind == "ui" and args.host not in LOOPBACK:
        p.error("`make ui` is for browsing on this machine; use `make server HOST=...` to share")
    store, artifacts = store_uris(args.store, args.artifacts)
    # Ctrl-C, `kill`, or make being stopped: always stop the server's process group. SIGINT is
    # set explicitly because a shell's background job inherits it ignored.
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, _interrupt)
    print(f"mrbench: starting mlflow {args.kind} on {redact(store)} (artifacts: {artifacts}) ...", flush=True)
    try:
        server = start(args.kind, store=store, artifacts=artifacts, host=args.host,
                       port=args.port, workers=args.workers, experiment=args.experiment,
                       timeout=args.timeout)
    except UIError as exc:
        print(f"mrbench: error: {exc}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:  # start() has already stopped what it started
        return 130
    try:
        print("\n" + hint(server, args.kind) + "\n", flush=True)
        return server.process.wait()
    except KeyboardInterrupt:
        return 0
    finally:
        server.stop()


if __name__ == "__main__":
    sys.exit(main())
