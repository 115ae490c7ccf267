"""A throw-away PostgreSQL cluster: initdb and pg_ctl in a temporary folder, on a free local port.

What the tests and ``roboharness bench scale`` run the PostgreSQL memory backend against. initdb and
postgres refuse to run as root (and CI runs as root), so as root the cluster belongs to an
unprivileged user (``postgres``, which Debian's package creates) and every server command runs
through ``runuser -u USER --``. The server listens on 127.0.0.1 only, with trust authentication for
local connections: nothing outside this machine can reach it, and it is removed on :meth:`stop`.

    with ThrowawayCluster() as pg:
        url = pg.new_bank_url()          # postgresql://postgres@127.0.0.1:PORT/postgres?schema=bank_1
"""

from __future__ import annotations

import glob
import os
import pwd
import shutil
import socket
import subprocess
import tempfile
from pathlib import Path

from core.errors import StoreError

SETUP_HINT = "PostgreSQL's server binaries were not found: scripts/setup.sh installs Debian's postgresql package"


def find_bindir() -> Path:
    """$ROBOHARNESS_PG_BINDIR, else the newest /usr/lib/postgresql/*/bin, else initdb on PATH."""
    override = os.environ.get("ROBOHARNESS_PG_BINDIR")
    candidates = [override] if override else sorted(glob.glob("/usr/lib/postgresql/*/bin"),
                                                    key=lambda p: int(Path(p).parent.name))[::-1]
    on_path = shutil.which("initdb")
    if not override and on_path:
        candidates.append(str(Path(on_path).resolve().parent))
    for c in candidates:
        if c and (Path(c) / "initdb").exists() and (Path(c) / "pg_ctl").exists():
            return Path(c)
    raise StoreError(SETUP_HINT, details={"searched": candidates})


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


class ThrowawayCluster:
    """``durable=False`` turns fsync off (test speed); benchmarks keep PostgreSQL's defaults."""

    def __init__(self, *, durable: bool = False, user: str = "postgres") -> None:
        self.bindir = find_bindir()
        self.durable = durable
        self.as_root = os.geteuid() == 0
        self.user = user if self.as_root else pwd.getpwuid(os.geteuid()).pw_name
        self.folder: Path | None = None
        self.port = 0
        self._banks = 0

    # ---- lifecycle -------------------------------------------------------------------------
    def start(self) -> ThrowawayCluster:
        self.folder = Path(tempfile.mkdtemp(prefix="rh-pg-"))
        if self.as_root:
            try:
                entry = pwd.getpwnam(self.user)
            except KeyError as exc:
                raise StoreError(f"no user {self.user!r} to run PostgreSQL as (root may not): {SETUP_HINT}") from exc
            os.chown(self.folder, entry.pw_uid, entry.pw_gid)
        self._run("initdb", "-D", str(self.folder / "data"), "-A", "trust", "-U", "postgres", "-E", "UTF8",
                  "--no-sync", "--no-instructions")
        for _ in range(3):  # another process may take the free port between the probe and the bind
            self.port = _free_port()
            opts = (f"-p {self.port} -k {self.folder} -c listen_addresses=127.0.0.1 -c max_connections=60 "
                    f"-c shared_buffers=64MB{'' if self.durable else ' -c fsync=off -c synchronous_commit=off'}")
            done = self._run("pg_ctl", "-D", str(self.folder / "data"), "-o", opts, "-l", str(self.folder / "log"),
                             "-w", "-t", "60", "start", check=False)
            if done.returncode == 0:
                return self
        log = (self.folder / "log").read_text()[-2000:] if (self.folder / "log").exists() else ""
        self.stop()
        raise StoreError(f"the throw-away PostgreSQL cluster did not start: {done.stderr.strip()} {log}")

    def stop(self) -> None:
        if self.folder is None:
            return
        if (self.folder / "data" / "postmaster.pid").exists():
            self._run("pg_ctl", "-D", str(self.folder / "data"), "-m", "immediate", "-w", "-t", "60", "stop",
                      check=False)
        shutil.rmtree(self.folder, ignore_errors=True)
        self.folder = None

    def __enter__(self) -> ThrowawayCluster:
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.stop()

    # ---- addresses -------------------------------------------------------------------------
    @property
    def url(self) -> str:
        return f"postgresql://postgres@127.0.0.1:{self.port}/postgres"

    def new_bank_url(self, prefix: str = "bank") -> str:
        """A URL naming a schema no bank of this cluster has used yet."""
        self._banks += 1
        return f"{self.url}?schema={prefix}_{self._banks}"

    def _run(self, tool: str, *args: str, check: bool = True) -> subprocess.CompletedProcess[str]:
        cmd = [str(self.bindir / tool), *args]
        if self.as_root:
            cmd = ["runuser", "-u", self.user, "--", *cmd]
        done = subprocess.run(cmd, capture_output=True, text=True, timeout=120, cwd=self.folder)
        if check and done.returncode != 0:
            raise StoreError(f"{tool} failed ({done.returncode}): {done.stderr.strip()[-2000:]}")
        return done
