"""The commissioning record: which config was checked, when, and what each chamber did.

Written here (YAML), judged by the core (softarm.commissioning_problem, the
daemon's own check, cpp/src/commissioning.cpp): a record matches a config when
it passed and its `config_hash` is the core's hash of that config (its file
and its robot file, byte for byte). Any change to either needs a new record.
"""

from __future__ import annotations

import os
import socket
from dataclasses import dataclass, field
from datetime import datetime, timezone
from pathlib import Path
from typing import Any, Dict, List, Optional, Sequence

import yaml

from softarm.commission.procedure import ChamberResult

__all__ = ["Record", "check_record", "default_record_path", "read_record", "write_record"]


@dataclass
class Record:
    config: str
    config_hash: str
    date: str
    passed: bool
    chambers: List[Dict[str, Any]] = field(default_factory=list)
    extra: Dict[str, Any] = field(default_factory=dict)


def default_record_path(config: Path) -> Path:
    """Where the daemon's config says its record is (controller.commissioning.record),
    else commissioning.yaml beside the config."""
    document = yaml.safe_load(Path(config).read_text()) or {}
    section = (document.get("controller") or {}).get("commissioning") or {}
    record = section.get("record")
    if record:
        p = Path(record)
        return p if p.is_absolute() else (Path(config).parent / p)
    return Path(config).parent / "commissioning.yaml"


def write_record(path: Path, config: Path, results: Sequence[ChamberResult], **extra: Any) -> Record:
    import softarm

    record = Record(config=str(Path(config).resolve()), config_hash=softarm.config_hash(str(config)),
                    date=datetime.now(timezone.utc).isoformat(timespec="seconds"),
                    passed=bool(results) and all(r.passed for r in results),
                    chambers=[r.as_dict() for r in results],
                    extra={"host": socket.gethostname(), "user": os.environ.get("USER", ""), **extra})
    document = {"config": record.config, "config_hash": record.config_hash, "date": record.date,
                "passed": record.passed, **record.extra, "chambers": record.chambers}
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text("# softarm commissioning record (softarm commission): the daemon and softarm run --hardware\n"
                   "# accept closed-loop tasks only while this passed and config_hash matches their config.\n"
                   + yaml.safe_dump(document, sort_keys=False, default_flow_style=None, width=110))
    os.replace(tmp, path)  # never a torn record
    return record


def read_record(path: Path) -> Optional[Dict[str, Any]]:
    path = Path(path)
    if not path.is_file():
        return None
    return yaml.safe_load(path.read_text())


def check_record(record: Path, config: Path) -> str:
    """Why the record does not permit closed loop for `config` ("" when it does) — the core's check."""
    import softarm

    return softarm.commissioning_problem(str(record), str(config))
