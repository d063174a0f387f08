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
  `--auth` runs MLflow's basic-auth app (every request needs a user and password; workers
  send `MLFLOW_TRACKING_USERNAME`/`MLFLOW_TRACKING_PASSWORD`). Without it the server only
  binds beyond loopback with `--allow-open`: anyone reaching the port could read, create and
  delete experiments.

Secrets never go on a command line (any local user sees those in `ps`): the store URI reaches
MLflow as MLFLOW_BACKEND_STORE_URI, the admin password as MLFLOW_AUTH_ADMIN_PASSWORD or
inside the auth config file (MLFLOW_AUTH_CONFIG_PATH).

Usable from Python (tests start a server with `start(...)` and stop it with `Server.stop`).
"""
from __future__ import annotations

import argparse
import configparser
import contextlib
import errno
import os
import secrets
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


ADMIN_USER_ENV = "MLFLOW_AUTH_ADMIN_USERNAME"  # MLflow's own variables (mlflow.server.auth)
ADMIN_PASSWORD_ENV = "MLFLOW_AUTH_ADMIN_PASSWORD"
AUTH_CONFIG_ENV = "MLFLOW_AUTH_CONFIG_PATH"
STORE_ENV = "MLFLOW_BACKEND_STORE_URI"  # `mlflow server` reads --backend-store-uri from it
SECRET_KEY_ENV = "MLFLOW_FLASK_SERVER_SECRET_KEY"  # CSRF key the basic-auth app requires
DEFAULT_PERMISSION = "READ"  # MLflow's default: other users read; the admin grants EDIT
# MLflow checks the password (scrypt, slow by design) on every request unless it caches
# successful logins; a worker makes dozens of requests per grid point. A password changed or a
# user deleted through the API is refused by every server process within this many seconds.
AUTH_CACHE_SECONDS = 60


@dataclass
class Auth:
    """Basic authentication for `mlflow server --app-name basic-auth`: the config file MLflow
    reads (MLFLOW_AUTH_CONFIG_PATH) and the admin login this process uses itself."""

    config_path: Path
    username: str
    password: str = field(repr=False)
    warnings: list[str] = field(default_factory=list)


def auth_setup(config: str | os.PathLike | None = None, *, home: Path | None = None) -> Auth:
    """The authentication of `make server AUTH=1` / `AUTH_CONFIG=FILE`.

    With `config` (default: $MLFLOW_AUTH_CONFIG_PATH): MLflow's basic-auth ini ([mlflow] default_permission, database_uri,
    admin_username, admin_password); MLFLOW_AUTH_ADMIN_USERNAME/_PASSWORD in the environment
    take precedence, as in MLflow. Without: the admin password must be in the environment
    (MLFLOW_AUTH_ADMIN_PASSWORD; user MLFLOW_AUTH_ADMIN_USERNAME, default `admin`) and a
    config without secrets is written beside the project store (users in mlruns/basic_auth.db).
    """
    config = config or os.environ.get(AUTH_CONFIG_ENV) or None
    user_env = os.environ.get(ADMIN_USER_ENV) or None
    password_env = os.environ.get(ADMIN_PASSWORD_ENV) or None
    warnings: list[str] = []
    if config:
        path = Path(config).expanduser().resolve()
        if not path.is_file():
            raise UIError(f"AUTH_CONFIG={config}: no such file. Write one like MLflow's "
                          "basic_auth.ini ([mlflow] with default_permission, database_uri, "
                          "admin_username, admin_password), or drop AUTH_CONFIG and export "
                          f"{ADMIN_PASSWORD_ENV}.")
        cp = configparser.ConfigParser()
        try:
            cp.read(path)
        except configparser.Error as exc:
            raise UIError(f"AUTH_CONFIG={path} is not an ini file: {exc}") from None
        sec = cp["mlflow"] if cp.has_section("mlflow") else {}
        missing = [k for k in ("default_permission", "database_uri") if not sec.get(k)]
        if missing:
            raise UIError(f"AUTH_CONFIG={path} lacks {', '.join(missing)} in its [mlflow] "
                          "section (e.g. default_permission = READ, database_uri = "
                          "sqlite:////path/to/basic_auth.db).")
        username = user_env or sec.get("admin_username") or None
        password = password_env or sec.get("admin_password") or None
        if sec.get("admin_password") and path.stat().st_mode & 0o077:
            warnings.append(f"{path} holds the admin password and other users can read it: "
                            f"chmod 600 {shlex.quote(str(path))}")
        where = f"admin_password in {path} or {ADMIN_PASSWORD_ENV}"
    else:
        home = home or Path(tracking.default_store()[0][len("sqlite:///"):]).parent
        home.mkdir(parents=True, exist_ok=True)
        path = home / "basic_auth.ini"
        username = user_env or "admin"
        password = password_env
        text = ("# Written by `make server AUTH=1` (mrbench/ui.py); holds no password: MLflow\n"
                f"# reads it from {ADMIN_PASSWORD_ENV} when it creates the admin user.\n"
                "[mlflow]\n"
                f"default_permission = {DEFAULT_PERMISSION}\n"
                f"database_uri = sqlite:///{home / 'basic_auth.db'}\n"
                f"admin_username = {username}\n"
                f"auth_cache_ttl_seconds = {AUTH_CACHE_SECONDS}\n"
                "authorization_function = mlflow.server.auth:authenticate_request_basic_auth\n")
        if not path.exists() or path.read_text() != text:
            fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o600)
            with os.fdopen(fd, "w") as f:
                f.write(text)
        where = f"{ADMIN_PASSWORD_ENV} (or AUTH_CONFIG=FILE with admin_password)"
    if not username:
        raise UIError(f"authentication needs the admin user name: admin_username in the auth "
                      f"config or {ADMIN_USER_ENV}.")
    if not password:
        raise UIError(
            f"authentication needs the admin password, from {where}; e.g. `read -rs "
            f"{ADMIN_PASSWORD_ENV}; export {ADMIN_PASSWORD_ENV}` (never on the command line, "
            "which other users see in `ps`). At least 12 characters.")
    if len(password) < 12:
        raise UIError(f"the admin password must be at least 12 characters (MLflow's rule); "
                      f"set a longer one in {where}.")
    return Auth(path, username, password, warnings)


def check_exposure(host: str, auth: Auth | None, allow_open: bool) -> None:
    """Refuse an unauthenticated server beyond loopback unless the user said so."""
    if host in LOOPBACK or auth is not None or allow_open:
        return
    raise UIError(
        f"refusing to serve the store on {host} without authentication: anyone who can reach "
        "the port could read, create and delete experiments and runs. Either turn on MLflow's "
        f"basic auth (`export {ADMIN_PASSWORD_ENV}=...` then `make server HOST={host} AUTH=1`, "
        "or AUTH_CONFIG=FILE; workers then set MLFLOW_TRACKING_USERNAME/PASSWORD), or, on a "
        f"network you trust, say so: `make server HOST={host} ALLOW_OPEN=1` (--allow-open).")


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


def check_auth_app() -> None:
    """MLflow's basic-auth app needs Flask-WTF (its `auth` extra); say so before a slow start."""
    try:
        import flask_wtf  # noqa: F401
    except ImportError:
        raise UIError("authentication (MLflow's basic-auth app) needs Flask-WTF, MLflow's "
                      f"`auth` extra: {Path(sys.executable).parent / 'pip'} install "
                      "'Flask-WTF<2'") from None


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
                   extra: Sequence[str] = (), auth: bool = False) -> list[str]:
    """The `mlflow ui|server` command line (MLflow's CLI from this interpreter's venv). The
    store is not on it (a database URI may hold a password): see `mlflow_environ`."""
    if kind not in ("ui", "server"):
        raise ValueError(f"kind must be 'ui' or 'server', not {kind!r}")
    store, artifacts = store_uris(store, artifacts)
    workers = workers if workers is not None else default_workers(kind, store)
    cmd = [sys.executable, "-m", "mlflow", kind,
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
    if auth:
        cmd += ["--app-name", "basic-auth"]
    return cmd + list(extra)


def mlflow_environ(store: str | None = None, auth: Auth | None = None) -> dict[str, str]:
    """The variables that carry what must not be on the command line: the store URI (and,
    with `auth`, the auth config path, the admin password and a CSRF key if none is set)."""
    env = {STORE_ENV: store_uris(store)[0]}
    if auth is not None:
        env[AUTH_CONFIG_ENV] = str(auth.config_path)
        env[ADMIN_USER_ENV] = auth.username
        env[ADMIN_PASSWORD_ENV] = auth.password
        env[SECRET_KEY_ENV] = os.environ.get(SECRET_KEY_ENV) or secrets.token_hex(32)
    return env


def local_url(host: str, port: int) -> str:
    """Where this machine reaches the server (a wildcard bind is reached on loopback)."""
    if host in ("0.0.0.0", "::", ""):
        host = DEFAULT_HOST
    if ":" in host:
        host = f"[{host}]"
    return f"http://{host}:{port}"


# The runs view the printed link opens: MLflow 3 restores a "shared view state" (its Share
# button) from the experiment tag `mlflow.sharedViewState.<key>` when the URL carries
# `viewStateShareKey=<key>` and no filter or sort of its own; that state holds the visible
# columns, their widths and the sort, so the link shows accuracy and the grid's params.
VIEW_KEY = "mrbench-runs"
VIEW_TAG_PREFIX = "mlflow.sharedViewState."
VIEW_COLUMNS = ("metrics.`accuracy_mean`", "params.`model`", "params.`modality`", "params.`labeled_pct`",
                "params.`protocol`")
GRID_POINTS_ONLY = f"tags.`{tracking.RUN_KIND_TAG}` = 'grid_point'"


def default_view_state() -> dict:
    """The shared view state: grid points only (fold runs would fill MLflow's 100-run pages
    and push table 1 behind "Load more"), sorted by name (T1 first), the columns above."""
    return {"searchFilter": GRID_POINTS_ONLY, "orderByKey": "tags.`mlflow.runName`", "orderByAsc": True,
            "lifecycleFilter": "Active", "selectedColumns": list(VIEW_COLUMNS)}


def set_up_view(c, experiment_id: str) -> None:
    """Tag the experiment as model training (not GenAI) and store the default view state."""
    import json

    exp = c.get_experiment(experiment_id)
    if exp.tags.get(tracking.EXPERIMENT_KIND_TAG) != tracking.EXPERIMENT_KIND:
        c.set_experiment_tag(experiment_id, tracking.EXPERIMENT_KIND_TAG, tracking.EXPERIMENT_KIND)
    state = json.dumps(default_view_state(), sort_keys=True)
    if exp.tags.get(VIEW_TAG_PREFIX + VIEW_KEY) != state:
        c.set_experiment_tag(experiment_id, VIEW_TAG_PREFIX + VIEW_KEY, state)


def runs_url(base_url: str, experiment_id: str | None, *, search: str | None = None,
             order_by: str | None = None, ascending: bool = False) -> str:
    """The experiment's runs view (not its traces overview). Without filter or sort: the
    default view state (columns shown, see `default_view_state`); with them, MLflow's own URL
    state (`searchFilter`, `orderByKey`, `orderByAsc`), which then replaces that view."""
    if experiment_id is None:
        return f"{base_url}/#/experiments"
    query = {"workflowType": "machine_learning"}
    if search:
        query["searchFilter"] = search
    if order_by:
        query["orderByKey"] = order_by
        query["orderByAsc"] = "true" if ascending else "false"
    if not (search or order_by):
        query["viewStateShareKey"] = VIEW_KEY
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
    auth: Auth | None = None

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


def find_experiment(tracking_uri: str, name: str = DEFAULT_EXPERIMENT, create: bool = False,
                    auth: Auth | None = None) -> str | None:
    """The experiment's id through the server; created there (artifacts proxied by the
    server) when `create`, as the grid's StoreCallback would. With `auth`, as its admin."""
    from mlflow.exceptions import MlflowException
    from mlflow.tracking import MlflowClient

    with _credentials(auth):
        c = MlflowClient(tracking_uri=tracking_uri)
        try:
            exp = c.get_experiment_by_name(name)
            exp_id = exp.experiment_id if exp is not None else (c.create_experiment(name) if create else None)
            if exp_id is not None:
                try:
                    set_up_view(c, exp_id)
                except MlflowException as exc:  # a read-only login: the link still works, columns hidden
                    print(f"mrbench.ui: could not store the default runs view ({exc})", file=sys.stderr)
            return exp_id
        except MlflowException as exc:
            if auth is not None and ("401" in str(exc) or "nauthorized" in str(exc)):
                raise UIError(
                    f"the server refused the admin login '{auth.username}' ({exc}). MLflow "
                    "uses the configured admin password only when it first creates the user; "
                    "give the password the user has in the auth database (database_uri in "
                    f"{auth.config_path}), or change it there with MLflow's update-password "
                    "API.") from None
            raise


@contextlib.contextmanager
def _credentials(auth: Auth | None):
    """MLflow's client reads its login from MLFLOW_TRACKING_USERNAME/PASSWORD."""
    if auth is None:
        yield
        return
    keys = ("MLFLOW_TRACKING_USERNAME", "MLFLOW_TRACKING_PASSWORD")
    old = {k: os.environ.get(k) for k in keys}
    os.environ.update(dict(zip(keys, (auth.username, auth.password))))
    try:
        yield
    finally:
        for k, v in old.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v


def start(kind: str = "server", *, store: str | None = None, artifacts: str | None = None,
          host: str = DEFAULT_HOST, port: int = DEFAULT_PORT, workers: int | None = None,
          experiment: str = DEFAULT_EXPERIMENT, log_path: str | Path | None = None,
          timeout: float = 120.0, extra: Sequence[str] = (), auth: Auth | None = None,
          allow_open: bool = False) -> Server:
    """Start `mlflow ui|server`, wait until it answers, look up (server: create) the
    experiment, and return the running `Server`. Output goes to `log_path` if given.
    `auth`: MLflow's basic-auth app; without it a non-loopback `host` needs `allow_open`."""
    check_exposure(host, auth, allow_open)
    if port == 0:
        port = free_port(DEFAULT_HOST if host in ("0.0.0.0", "::") else host)
    check_port_free(host, port, kind)
    check_driver(store_uris(store, artifacts)[0])
    if auth is not None:
        check_auth_app()
    cmd = mlflow_command(kind, store=store, artifacts=artifacts, host=host, port=port,
                         workers=workers, extra=extra, auth=auth is not None)
    log = open(log_path, "ab") if log_path else None
    env = dict(os.environ)
    env.pop("MLFLOW_TRACKING_URI", None)  # the server's store is its own, not a client URI
    for k in ("MLFLOW_TRACKING_USERNAME", "MLFLOW_TRACKING_PASSWORD"):
        env.pop(k, None)  # a client login has no business in the server
    if auth is None:  # an ambient auth config must not switch the plain server's behaviour
        env.pop(AUTH_CONFIG_ENV, None)
    env.update(mlflow_environ(store, auth))
    # MLflow 3's job runner (GenAI scorers) adds ~9 processes and seconds of start-up on
    # 2 cores; mrbench never uses it. Set the variable to true to keep it.
    env.setdefault("MLFLOW_SERVER_ENABLE_JOB_EXECUTION", "false")
    proc = subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT if log else None,
                            stdin=subprocess.DEVNULL, start_new_session=True, env=env)
    server = Server(proc, local_url(host, port), cmd, Path(log_path) if log_path else None,
                    experiment_name=experiment, _log=log, auth=auth)
    try:
        wait_until_ready(server, timeout)
        server.experiment_id = find_experiment(server.url, experiment,
                                               create=(kind == "server"), auth=auth)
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
            "  (grid points sorted by name, with accuracy_mean, labeled_pct, modality, model and",
            "  protocol shown: a shared view stored in the experiment; 'Exit shared view' leaves it)",
            f"  best mean accuracy first: {best}",
            "  (a link with a filter or sort of its own, like this one, starts MLflow's metric and",
            "  param columns hidden: 'Columns' above the table adds them)",
            "Filter (the search box above the table), e.g.:",
            *[f"  {f}" for f in FILTER_EXAMPLES],
            "Each grid point is a parent run; clear the search box to expand it into its fold runs.",
        ]
    if kind == "server":
        host = server.command[server.command.index("--host") + 1]
        reach = server.url if host in LOOPBACK else f"http://{host_name()}:{server.url.rsplit(':', 1)[1]}"
        lines += ["Workers log here with:",
                  f"  export MLFLOW_TRACKING_URI={reach}"]
        if server.auth is not None:
            lines += [f"  export MLFLOW_TRACKING_USERNAME={server.auth.username}",
                      "  read -rs MLFLOW_TRACKING_PASSWORD; export MLFLOW_TRACKING_PASSWORD"
                      "   # that user's password",
                      f"  (users and permissions: {server.url}/signup as admin, or "
                      "mlflow.server.auth.client.AuthServiceClient)"]
        elif host not in LOOPBACK:
            lines += ["  (no authentication: anyone reaching this port can change the store)"]
        lines += ["  python -m mrbench -m hydra/launcher=joblib hydra.launcher.n_jobs=2 "
                  "+experiment=table1"]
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
    p.add_argument("--store", default=None,
                   help=f"SQLAlchemy URI (default: ${STORE_ENV}, else the project's SQLite store);"
                        f" with a password export {STORE_ENV} instead (argv shows in ps)")
    p.add_argument("--artifacts", default=None, help="artifacts destination (default: mlruns/artifacts)")
    p.add_argument("--workers", type=int, default=None, help="uvicorn workers (default: 1 on SQLite)")
    p.add_argument("--experiment", default=DEFAULT_EXPERIMENT)
    p.add_argument("--timeout", type=float, default=180.0, help="seconds to wait for the server")
    p.add_argument("--auth", action="store_true",
                   help=f"server: MLflow basic auth (admin password from ${ADMIN_PASSWORD_ENV})")
    p.add_argument("--auth-config", default=None, metavar="FILE",
                   help="server: MLflow basic-auth ini (implies --auth)")
    p.add_argument("--allow-open", action="store_true",
                   help="server: bind beyond loopback without authentication")
    args = p.parse_args(argv)
    if args.kind == "ui" and args.host not in LOOPBACK:
        p.error("`make ui` is for browsing on this machine; use `make server HOST=...` to share")
    if args.kind == "ui" and (args.auth or args.auth_config or args.allow_open):
        p.error("--auth/--auth-config/--allow-open are for `make server`")
    if args.store and urllib.parse.urlsplit(args.store).password:
        print(f"mrbench: warning: the store password is on a command line, where every local "
              f"user sees it (ps); export {STORE_ENV}=... instead of STORE=/--store.",
              file=sys.stderr, flush=True)
    auth = None
    try:
        if args.auth or args.auth_config:
            auth = auth_setup(args.auth_config)
            for w in auth.warnings:
                print(f"mrbench: warning: {w}", file=sys.stderr, flush=True)
        check_exposure(args.host, auth, args.allow_open)
    except UIError as exc:
        print(f"mrbench: error: {exc}", file=sys.stderr)
        return 1
    store, artifacts = store_uris(args.store or os.environ.get(STORE_ENV), args.artifacts)
    # Ctrl-C, `kill`, or make being stopped: always stop the server's process group. SIGINT is
    # set explicitly because a shell's background job inherits it ignored.
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, _interrupt)
    print(f"mrbench: starting mlflow {args.kind} on {redact(store)} (artifacts: {artifacts})"
          + (f", basic auth ({auth.config_path})" if auth else "") + " ...", flush=True)
    try:
        server = start(args.kind, store=store, artifacts=artifacts, host=args.host,
                       port=args.port, workers=args.workers, experiment=args.experiment,
                       timeout=args.timeout, auth=auth, allow_open=args.allow_open)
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
