"""DDS domains claimed on this machine, so that two missions or test sessions never share one.

Two runs on one ROS_DOMAIN_ID exchange messages: a recorder records the other run's fleet, a
simulator takes the other run's headings. A claim is an exclusive lock on a file per domain id,
held by the process for its lifetime; its children (the nodes, a test's mission runner) inherit
it through PDF_PLANNER_DOMAIN_CLAIMED.
"""
from __future__ import annotations

import fcntl
import os
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import IO

CLAIMED = 'PDF_PLANNER_DOMAIN_CLAIMED'
"""Environment variable naming the domain id a parent process holds for its children."""

DOMAIN_IDS = range(1, 102)
"""The ids claim_free chooses from (every id the mission runner accepts but 0)."""


def lock_path(domain_id: int) -> Path:
    """The lock file of domain_id."""
    return Path(tempfile.gettempdir()) / 'pdf_planner_domains' / f'{domain_id}.lock'


@dataclass
class DomainClaim:
    """A held domain id (lock None: held by a parent process)."""

    domain_id: int
    lock: IO[str] | None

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
    path = lock_path(domain_id)
    path.parent.mkdir(parents=True, exist_ok=True)
    lock = path.open('a+', encoding='utf-8')
    try:
        fcntl.flock(lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        lock.close()
        return None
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
