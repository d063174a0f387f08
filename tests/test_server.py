"""`make server`: one MLflow tracking server that many workers log to.

The joblib launcher's 2 worker processes, pointed at the server by MLFLOW_TRACKING_URI (as
SLURM jobs would be), must record every grid point exactly once, in the mrbench experiment
(not Default), with their artifacts in the server's explicit artifacts destination.
"""
from __future__ import annotations

import os
import shutil
import socket
import subprocess
import sys
from pathlib import Path

import pytest
from mlflow.tracking import MlflowClient

from mrbench import tracking, ui

ROOT = Path(__file__).resolve().parent.parent
GRID = {"modality": ["force", "temperature"], "labeled_pct": ["4", "100"]}


@pytest.fixture
def ui_home(tmp_path, monkeypatch, empty_store_file):
    """A project folder in tmp_path whose default store `make server` opens (already migrated, as
    after a first `make tables`: a copy of the session's template); no MLFLOW_TRACKING_URI, as in
    a fresh shell."""
    (tmp_path / "mlruns").mkdir()
    shutil.copy(empty_store_file, tmp_path / "mlruns" / "mlflow.db")
    monkeypatch.setenv("MRBENCH_HOME", str(tmp_path))
    monkeypatch.delenv("MLFLOW_TRACKING_URI", raising=False)
    monkeypatch.delenv(tracking.EXPERIMENT_ENV, raising=False)
    return tmp_path


@pytest.fixture
def ui_tracking_server(ui_home, tmp_path):
    """`make server` on a free loopback port; stopped (process group) whatever happens."""
    with ui.start("server", port=0, log_path=tmp_path / "mlflow-server.log", timeout=180) as server:
        yield server


def test_server_command_line_for_another_database():
    cmd = ui.mlflow_command("server", store="postgresql://user:pw@db.example/mrbench",
                            artifacts="s3://bucket/mrbench", host="127.0.0.1", port=5123)
    assert cmd[1:4] == ["-m", "mlflow", "server"]
    assert "--backend-store-uri" not in cmd and not any("pw@" in a for a in cmd)  # ps shows argv
    env = ui.mlflow_environ("postgresql://user:pw@db.example/mrbench")
    assert env == {"MLFLOW_BACKEND_STORE_URI": "postgresql://user:pw@db.example/mrbench"}
    assert cmd[cmd.index("--artifacts-destination") + 1] == "s3://bucket/mrbench"
    assert "--serve-artifacts" in cmd and cmd[cmd.index("--port") + 1] == "5123"
    assert "--workers" not in cmd, "a real database keeps MLflow's default workers"
    assert "--allowed-hosts" not in cmd, "loopback keeps MLflow's default (localhost) hosts"


def test_default_server_uses_the_project_store(ui_home):
    cmd = ui.mlflow_command("server")
    assert ui.mlflow_environ()["MLFLOW_BACKEND_STORE_URI"] == f"sqlite:///{ui_home / 'mlruns' / 'mlflow.db'}"
    assert cmd[cmd.index("--artifacts-destination") + 1] == (ui_home / "mlruns" / "artifacts").as_uri()
    assert cmd[cmd.index("--workers") + 1] == "1"
    shared = ui.mlflow_command("server", host="0.0.0.0", port=5000)
    hosts = shared[shared.index("--allowed-hosts") + 1].split(",")
    assert socket.gethostname() in hosts and f"{socket.gethostname()}:5000" in hosts and "localhost" in hosts


def test_port_in_use_names_the_port_and_the_fix(ui_home):
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        s.listen()
        port = s.getsockname()[1]
        with pytest.raises(ui.UIError, match=rf"port {port} on 127.0.0.1 is already in use.*PORT={port + 1}"):
            ui.start("server", port=port)


def test_joblib_workers_record_every_grid_point_once(ui_tracking_server, tmp_path):
    server = ui_tracking_server
    workdir = tmp_path / "elsewhere"  # where the workers run: nothing may be written here
    workdir.mkdir()
    env = dict(os.environ, MLFLOW_TRACKING_URI=server.url, PYTHONPATH=str(ROOT))
    cmd = [sys.executable, "-m", "mrbench", "-m", "hydra/launcher=joblib", "hydra.launcher.n_jobs=2",
           "profile=smoke", "model=svm", f"cache_dir={tmp_path}/cache", f"hydra.sweep.dir={tmp_path}/multirun",
           *(f"{axis}={','.join(values)}" for axis, values in GRID.items())]
    proc = subprocess.run(cmd, cwd=workdir, env=env, capture_output=True, text=True, timeout=420)
    assert proc.returncode == 0, f"sweep failed:\n{proc.stdout[-3000:]}\n{proc.stderr[-3000:]}"

    c = MlflowClient(tracking_uri=server.url)
    exp = c.get_experiment_by_name("mrbench")
    assert exp.experiment_id == server.experiment_id
    parents = c.search_runs([exp.experiment_id], filter_string="tags.`mrbench.run_kind` = 'grid_point'")
    points = sorted((r.data.params["modality"], r.data.tags["axis_value"]) for r in parents)
    expected = sorted((m, p) for m in GRID["modality"] for p in GRID["labeled_pct"])
    assert points == expected, "every grid point exactly once"
    assert {r.info.status for r in parents} == {"FINISHED"}
    assert {r.data.params["model"] for r in parents} == {"svm"}
    folds = c.search_runs([exp.experiment_id], filter_string="tags.`mrbench.run_kind` = 'fold'")
    assert len(folds) == 2 * len(parents), "smoke profile: two folds per grid point"
    assert not c.search_runs(["0"]), "runs landed in the Default experiment"

    # Artifacts went through the server into its explicit destination, not a local folder.
    assert exp.artifact_location.startswith("mlflow-artifacts:")
    names = {a.path for a in c.list_artifacts(parents[0].info.run_id)}
    assert {"config.yaml", "folds.csv", "confusion.csv"} <= names
    dest = tmp_path / "mlruns" / "artifacts"
    assert len(list(dest.rglob("folds.csv"))) == len(parents)
    assert not any(p.name in ("mlruns", "mlartifacts", "mlflow.db") for p in workdir.rglob("*")), \
        f"workers wrote a local store in their working folder: {sorted(workdir.rglob('*'))}"


def test_postgresql_store_without_its_driver_says_what_to_install(ui_home):
    pytest.importorskip("sqlalchemy")
    try:
        import psycopg2  # noqa: F401
    except ImportError:
        pass
    else:
        pytest.skip("psycopg2 is installed here")
    with pytest.raises(ui.UIError, match=r"pip install psycopg2-binary") as err:
        ui.start("server", store="postgresql://user:secret@127.0.0.1/mrbench", port=0)
    assert "secret" not in str(err.value) and "user:***@" in str(err.value)


# ---------------------------------------------------------------- authentication
import json  # noqa: E402
import re  # noqa: E402
import stat  # noqa: E402
import urllib.error  # noqa: E402
import urllib.request  # noqa: E402
from base64 import b64encode  # noqa: E402

PASSWORD = "correct-horse-battery-staple-42"


@pytest.fixture
def auth_env(ui_home, monkeypatch):
    for k in ("MLFLOW_AUTH_ADMIN_USERNAME", "MLFLOW_AUTH_CONFIG_PATH", "MLFLOW_TRACKING_USERNAME",
              "MLFLOW_TRACKING_PASSWORD", "MLFLOW_FLASK_SERVER_SECRET_KEY",
              "MLFLOW_BACKEND_STORE_URI"):
        monkeypatch.delenv(k, raising=False)
    monkeypatch.setenv("MLFLOW_AUTH_ADMIN_PASSWORD", PASSWORD)
    return ui_home


def test_open_bind_beyond_loopback_is_refused(ui_home, capsys):
    for host in ("0.0.0.0", "192.0.2.7"):
        with pytest.raises(ui.UIError, match=rf"refusing to serve the store on {host} without "
                           r"authentication: anyone .* read, create and delete.*AUTH=1.*"
                           rf"make server HOST={host} ALLOW_OPEN=1"):
            ui.start("server", host=host, port=0)
    assert ui.main(["server", "--host", "0.0.0.0", "--port", "0"]) == 1
    assert "refusing to serve" in capsys.readouterr().err
    ui.check_exposure("0.0.0.0", None, allow_open=True)  # said explicitly: allowed
    ui.check_exposure("127.0.0.1", None, allow_open=False)  # loopback: as before


def test_auth_needs_a_password_from_the_environment_or_a_file(ui_home, monkeypatch, tmp_path):
    monkeypatch.delenv("MLFLOW_AUTH_ADMIN_PASSWORD", raising=False)
    monkeypatch.delenv("MLFLOW_AUTH_ADMIN_USERNAME", raising=False)
    with pytest.raises(ui.UIError, match=r"needs the admin password, from MLFLOW_AUTH_ADMIN_PASSWORD"
                       r".*never on the command line"):
        ui.auth_setup()
    monkeypatch.setenv("MLFLOW_AUTH_ADMIN_PASSWORD", "short")
    with pytest.raises(ui.UIError, match="at least 12 characters"):
        ui.auth_setup()
    with pytest.raises(ui.UIError, match="no such file"):
        ui.auth_setup(tmp_path / "nope.ini")
    bad = tmp_path / "bad.ini"
    bad.write_text("[mlflow]\nadmin_username = boss\n")
    with pytest.raises(ui.UIError, match="lacks default_permission, database_uri"):
        ui.auth_setup(bad)
    monkeypatch.delenv("MLFLOW_AUTH_ADMIN_PASSWORD")
    good = tmp_path / "auth.ini"
    good.write_text(f"[mlflow]\ndefault_permission = READ\ndatabase_uri = sqlite:///{tmp_path}/u.db\n"
                    f"admin_username = boss\nadmin_password = {PASSWORD}\n")
    good.chmod(0o644)
    a = ui.auth_setup(good)
    assert (a.username, a.password, a.config_path) == ("boss", PASSWORD, good)
    assert a.warnings and "chmod 600" in a.warnings[0] and PASSWORD not in repr(a)
    good.chmod(0o600)
    assert not ui.auth_setup(good).warnings


def test_generated_auth_config_holds_no_secret(auth_env):
    a = ui.auth_setup()
    text = a.config_path.read_text()
    assert a.config_path == auth_env / "mlruns" / "basic_auth.ini" and PASSWORD not in text
    assert f"database_uri = sqlite:///{auth_env / 'mlruns' / 'basic_auth.db'}" in text
    assert stat.S_IMODE(a.config_path.stat().st_mode) == 0o600
    # as MLflow's auth app reads it: logins cached (else every request pays a scrypt password check)
    from mlflow.server.auth.config import read_auth_config

    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("MLFLOW_AUTH_CONFIG_PATH", str(a.config_path))
        read = read_auth_config()
    assert read.auth_cache_ttl_seconds == ui.AUTH_CACHE_SECONDS > 0 and read.default_permission == "READ"
    cmd = ui.mlflow_command("server", auth=True)
    assert cmd[cmd.index("--app-name") + 1] == "basic-auth" and PASSWORD not in " ".join(cmd)
    env = ui.mlflow_environ(auth=a)
    assert env["MLFLOW_AUTH_CONFIG_PATH"] == str(a.config_path)
    assert env["MLFLOW_AUTH_ADMIN_PASSWORD"] == PASSWORD and env["MLFLOW_FLASK_SERVER_SECRET_KEY"]


def _make_n(*args):
    out = subprocess.run(["make", "-n", "-s", "STAMP=Makefile", *args], cwd=ROOT,
                         capture_output=True, text=True, check=True)
    return out.stdout.strip().splitlines()[-1], out.stderr


@pytest.mark.skipif(not shutil.which("make"), reason="no make")
def test_makefile_server_passes_secrets_by_environment():
    line, err = _make_n("server", "HOST=0.0.0.0", "AUTH=1", "AUTH_CONFIG=/etc/mrbench/auth.ini",
                        "STORE=postgresql://u:hunter2@db/mrbench", "PORT=5123")
    env, _, argv = line.partition(" .venv/bin/python ")
    assert env == "MLFLOW_BACKEND_STORE_URI='postgresql://u:hunter2@db/mrbench'"
    assert "hunter2" not in argv and "--store" not in argv
    assert re.search(r"-m mrbench.ui server --host 0.0.0.0 --port 5123 .*--auth "
                     r"--auth-config '/etc/mrbench/auth.ini'", argv), line
    assert "shows its password in ps" in err
    line, _ = _make_n("server", "HOST=0.0.0.0", "ALLOW_OPEN=1")
    assert line.endswith("--allow-open")
    line, err = _make_n("ui")
    assert line == ".venv/bin/python -m mrbench.ui ui --port 5000" and not err


def _request(url, method="GET", body=None, user=None, password=None):
    req = urllib.request.Request(url, method=method,
                                 data=None if body is None else json.dumps(body).encode(),
                                 headers={"Content-Type": "application/json"})
    if user is not None:
        req.add_header("Authorization",
                       "Basic " + b64encode(f"{user}:{password}".encode()).decode())
    try:
        with urllib.request.urlopen(req, timeout=30) as r:
            return r.status
    except urllib.error.HTTPError as e:
        return e.code


def _tree(pgid):
    """(pid, argv, environ) of every process in the server's process group."""
    out = []
    for d in Path("/proc").iterdir():
        if not d.name.isdigit():
            continue
        try:
            if os.getpgid(int(d.name)) != pgid:
                continue
            out.append((int(d.name), (d / "cmdline").read_bytes().replace(b"\0", b" ").decode(),
                        (d / "environ").read_bytes().decode(errors="replace")))
        except (OSError, ProcessLookupError):
            pass
    return out


def test_authenticated_server_refuses_anonymous_and_takes_a_worker(auth_env, tmp_path, empty_store_file):
    marker = "storemarker-7f3a"  # stands in for a database password in the store URI
    (tmp_path / marker).mkdir()
    shutil.copy(empty_store_file, tmp_path / marker / "mlflow.db")  # migrated once per session, not per server
    store = f"sqlite:///{tmp_path / marker / 'mlflow.db'}"
    auth = ui.auth_setup()
    with ui.start("server", store=store, port=0, auth=auth, timeout=180,
                  log_path=tmp_path / "mlflow-auth.log") as server:
        api = f"{server.url}/api/2.0/mlflow"
        # anonymous: refused, reading and writing
        assert _request(f"{api}/experiments/search", "POST", {"max_results": 5}) == 401
        assert _request(f"{api}/experiments/create", "POST", {"name": "intruder"}) == 401
        assert _request(f"{api}/experiments/create", "POST", {"name": "intruder"},
                        "admin", "wrong-password-123") == 401
        assert _request(f"{api}/experiments/search", "POST", {"max_results": 5},
                        "admin", PASSWORD) == 200
        assert server.experiment_id is not None  # created by the launcher, as the admin

        # nothing secret on any command line of the server's processes; it is in the environment
        procs = _tree(os.getpgid(server.process.pid))
        assert procs
        for pid, argv, environ in procs:
            assert PASSWORD not in argv and marker not in argv, argv
        assert any(f"MLFLOW_BACKEND_STORE_URI={store}" in environ for _, _, environ in procs)

        # a worker that authenticates logs a real grid point
        env = dict(os.environ, MLFLOW_TRACKING_URI=server.url, PYTHONPATH=str(ROOT),
                   MLFLOW_TRACKING_USERNAME="admin", MLFLOW_TRACKING_PASSWORD=PASSWORD)
        env.pop("MLFLOW_AUTH_ADMIN_PASSWORD")
        cmd = [sys.executable, "-m", "mrbench", "profile=smoke", "model=svm",
               "modality=temperature", f"cache_dir={tmp_path}/cache",
               f"hydra.run.dir={tmp_path}/run"]
        proc = subprocess.run(cmd, cwd=tmp_path, env=env, capture_output=True, text=True,
                              timeout=300)
        assert proc.returncode == 0, f"{proc.stdout[-2000:]}\n{proc.stderr[-2000:]}"
        c = MlflowClient(tracking_uri=server.url)
        with pytest.MonkeyPatch.context() as login:  # restores whatever was set before
            login.setenv("MLFLOW_TRACKING_USERNAME", "admin")
            login.setenv("MLFLOW_TRACKING_PASSWORD", PASSWORD)
            runs = c.search_runs([server.experiment_id],
                                 filter_string="tags.`mrbench.run_kind` = 'grid_point'")
        assert [(r.info.status, r.data.params["model"]) for r in runs] == [("FINISHED", "svm")]
        # without a login the same worker is turned away
        anon = {k: v for k, v in env.items() if not k.startswith("MLFLOW_TRACKING_USER")
                and k != "MLFLOW_TRACKING_PASSWORD"}
        proc = subprocess.run(cmd + ["force=true"], cwd=tmp_path, env=anon, capture_output=True,
                              text=True, timeout=300)
        assert proc.returncode != 0 and "401" in proc.stdout + proc.stderr


def test_make_ui_is_unchanged_loopback_and_without_login(auth_env, tmp_path):
    """`make ui` browses on this machine as before: no login, even with an admin password in
    the environment; the auth flags belong to `make server`."""
    with pytest.raises(SystemExit):
        ui.main(["ui", "--auth"])
    with ui.start("ui", port=0, timeout=180, log_path=tmp_path / "ui.log") as server:
        assert "--app-name" not in server.command and server.url.startswith("http://127.0.0.1:")
        assert _request(f"{server.url}/api/2.0/mlflow/experiments/search", "POST",
                        {"max_results": 5}) == 200


def test_auth_config_from_mlflows_own_variable(auth_env, monkeypatch, tmp_path):
    ini = tmp_path / "mine.ini"
    ini.write_text(f"[mlflow]\ndefault_permission = NO_PERMISSIONS\n"
                   f"database_uri = sqlite:///{tmp_path}/users.db\nadmin_username = boss\n")
    ini.chmod(0o600)
    monkeypatch.setenv("MLFLOW_AUTH_CONFIG_PATH", str(ini))
    a = ui.auth_setup()  # password from MLFLOW_AUTH_ADMIN_PASSWORD, the rest from the file
    assert (a.config_path, a.username, a.password) == (ini, "boss", PASSWORD)
