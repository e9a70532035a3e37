"""DDS-Security for a run: every node in its SROS2 enclave of a keystore."""
from __future__ import annotations

import os
from pathlib import Path


def enclave_of(name: str) -> str:
    """The SROS2 enclave a node of the run uses: /pdf_planner/<node name>."""
    return f'/pdf_planner/{name.replace("-", "_")}'


def use_keystore(keystore: Path, names: list[str]) -> None:
    """Start every node in its SROS2 enclave of keystore (DDS-Security: authenticated,
    encrypted, access-controlled): set ROS_SECURITY_* for them, after checking that the
    keystore holds each enclave; ValueError with the commands that make the missing ones."""
    missing = [enclave_of(name) for name in names
               if not (keystore / 'enclaves' / enclave_of(name).lstrip('/')).is_dir()]
    if not (keystore / 'public').is_dir() or missing:
        commands = [] if (keystore / 'public').is_dir() else [
            f'ros2 security create_keystore {keystore}']
        commands += [f'ros2 security create_enclave {keystore} {enclave}' for enclave in missing]
        shown = '; '.join(commands[:4]) + (f'; ... ({len(commands)} in all)'
                                           if len(commands) > 4 else '')
        raise ValueError(f'--keystore {keystore}: not a keystore with this run\'s enclaves '
                         f'(needs sros2, from a system ROS 2 install): {shown}')
    os.environ.update(ROS_SECURITY_KEYSTORE=str(keystore.resolve()), ROS_SECURITY_ENABLE='true',
                      ROS_SECURITY_STRATEGY='Enforce')
