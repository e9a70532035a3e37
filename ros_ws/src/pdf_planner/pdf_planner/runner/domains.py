"""DDS domains claimed on this machine, so that two missions or test sessions never share one.

Two runs on one ROS_DOMAIN_ID exchange messages: a recorder records the other run's fleet, a
simulator takes the other run's headings. A claim is an exclusive flock on a file per domain id
in one directory of the machine (LOCK_DIRECTORY, whatever TMPDIR says), held by the process for
its lifetime and by the node processes it passes the lock's descriptor to: the kernel releases
it when the last of them exits, however it ends (kill -9 included), and not before. Children
(the nodes, a test's mission runner) also learn of it through PDF_PLANNER_DOMAIN_CLAIMED.
"""
from __future__ import annotations

import fcntl
import os
from dataclasses import dataclass
from pathlib import Path
from typing import IO

CLAIMED = 'PDF_PLANNER_DOMAIN_CLAIMED'
"""Environment variable naming the domain id a parent process holds for its children."""

RUNNER_PID = 'PDF_PLANNER_RUNNER_PID'
"""Environment variable the mission runner gives its nodes: its pid. A node stops once that
process is gone (pdf_planner.nodes.executors), so that none outlives a killed runner and keeps
its domain."""

DOMAIN_IDS = range(1, 102)
"""The ids claim_free chooses from (every id the mission runner accepts but 0)."""


LOCK_DIRECTORY = (Path('/dev/shm') if os.path.isdir('/dev/shm') else Path('/var/tmp')) \
    / 'pdf_planner_domains'
"""Where the claims are, one for the machine: every user's runs share its DDS domains."""


def lock_path(domain_id: int) -> Path:
    """The lock file of domain_id."""
    return LOCK_DIRECTORY / f'{domain_id}.lock'


def open_lock(path: Path) -> IO[str]:
    """The lock file, created if need be in a directory every user may create files in (sticky,
    as /tmp); read-only if another user created it (flock does not need write access)."""
    if not path.parent.is_dir():
        path.parent.mkdir(parents=True, exist_ok=True)
        try:
            path.parent.chmod(0o1777)
        except PermissionError:
            pass
    try:
        return path.open('a+', encoding='utf-8')
    except PermissionError:
        return path.open('r', encoding='utf-8')


@dataclass
class DomainClaim:
    """A held domain id (lock None: held by a parent process)."""

    domain_id: int
    lock: IO[str] | None

    def descriptors(self) -> tuple[int, ...]:
        """The lock's file descriptor, for the processes that are to hold the claim too."""
        return () if self.lock is None else (self.lock.fileno(),)

    def release(self) -> None:
        """Give the domain up (closing the lock file releases it); children started from now
        on no longer inherit it."""
        if self.lock is not None:
            self.lock.close()
            self.lock = None
            if os.environ.get(CLAIMED) == str(self.domain_id):
                del os.environ[CLAIMED]


def claim(domain_id: int) -> DomainClaim | None:
    """Hold domain_id for this process and its children; None if another process holds it."""
    if os.environ.get(CLAIMED) == str(domain_id):
        return DomainClaim(domain_id, None)
    lock = open_lock(lock_path(domain_id))
    try:
        fcntl.flock(lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        lock.close()
        return None
    if lock.writable():
        lock.truncate(0)
        lock.write(str(os.getpid()))
        lock.flush()
    os.environ[CLAIMED] = str(domain_id)
    return DomainClaim(domain_id, lock)


def holder(domain_id: int) -> str:
    """The pid recorded by whoever holds domain_id ('' if unknown)."""
    try:
        return lock_path(domain_id).read_text(encoding='utf-8').strip()
    except OSError:
        return ''


def claim_free(preferred: int) -> DomainClaim:
    """Hold the first free id of DOMAIN_IDS from preferred on (cyclically).

    Raises:
        RuntimeError: if every id is held.
    """
    ids = list(DOMAIN_IDS)
    start = ids.index(preferred) if preferred in ids else 0
    for domain_id in ids[start:] + ids[:start]:
        held = claim(domain_id)
        if held is not None:
            return held
    raise RuntimeError(f'every ROS_DOMAIN_ID in {ids[0]}..{ids[-1]} is held on this machine')


def refusal(domain_id: int) -> str:
    """Why a run cannot use domain_id, with what to do."""
    pid = holder(domain_id)
    return (f'ROS_DOMAIN_ID {domain_id} is in use by another pdf_planner mission or test '
            f'session on this machine{f" (pid {pid})" if pid else ""}: their messages would '
            'mix; give this one another id (--domain-id or ROS_DOMAIN_ID)')
