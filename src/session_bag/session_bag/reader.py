"""Reading a bag: its files checked first, then rosbags' reader, every failure naming the file."""

from __future__ import annotations

from collections.abc import Iterable, Iterator
from pathlib import Path
from typing import TYPE_CHECKING, Any

import yaml

if TYPE_CHECKING:  # numpy is imported where blocks are written
    pass

from .integrity import Damage, check_file
from .layout import MAGIC, METADATA, YAML_LOADER, BagError, being_written, typestore

#: how a file the bag's metadata.yaml does not list is described (the start of its Damage.what)
UNLISTED = "not listed in metadata.yaml"


class UnsupportedStorageError(BagError):
    """A valid rosbag2 bag in a storage other than MCAP (e.g. sqlite3): a usage error, not damage."""


class DamagedBagError(BagError):
    """A bag with damaged or truncated MCAP files (session_bag.integrity): what pi2aan-bag-recover
    repairs. ``damages`` lists every damaged part; ``files`` the bag's files."""

    def __init__(self, path: Path, files: list[Path], damages: list[Damage]) -> None:
        self.path, self.files, self.damages = path, files, damages
        first = damages[0]
        more = f" (and {len(damages) - 1} more damaged part(s))" if len(damages) > 1 else ""
        if first.what.startswith(UNLISTED):
            hint = f"expected every .mcap file listed in metadata.yaml; run: pi2aan-bag-recover {path}"
        elif first.what.startswith("truncated"):
            hint = f"expected a closed MCAP file; run: pi2aan-bag-recover {path}"
        else:
            hint = f"expected an intact MCAP file; run: pi2aan-bag-recover {path}"
        super().__init__(f"{first.text()}{more}; {hint}")

    @property
    def skippable(self) -> bool:
        """Only chunks are damaged: a reader can leave them out and say so."""
        return all(d.in_chunk for d in self.damages)

    def skip_map(self) -> dict[Path, set[int]]:
        out: dict[Path, set[int]] = {}
        for d in self.damages:
            out.setdefault(d.file, set()).add(d.offset)
        return out


class BagReader:
    """A checked rosbags reader: every failure is a :class:`BagError` naming the file."""

    def __init__(self, path: Path, reader: Any) -> None:
        self.path = path
        self._reader = reader

    @property
    def topics(self) -> dict[str, str]:
        """Topic → message type."""
        return {c.topic: c.msgtype for c in self._reader.connections}

    @property
    def message_counts(self) -> dict[str, int]:
        out: dict[str, int] = {}
        for c in self._reader.connections:
            out[c.topic] = out.get(c.topic, 0) + c.msgcount
        return out

    @property
    def message_count(self) -> int:
        return self._reader.message_count

    @property
    def start_ns(self) -> int:
        return self._reader.start_time

    @property
    def end_ns(self) -> int:
        return self._reader.end_time

    def connections(self) -> list[Any]:
        return list(self._reader.connections)

    def qos(self, topic: str) -> list[Any]:
        for c in self._reader.connections:
            if c.topic == topic:
                return list(getattr(c.ext, "offered_qos_profiles", []) or [])
        return []

    def raw(self, topics: Iterable[str] | None = None) -> Iterator[tuple[str, str, int, bytes]]:
        """(topic, msgtype, bag stamp ns, CDR bytes) in bag-time order."""
        conns = self._reader.connections
        if topics is not None:
            wanted = set(topics)
            conns = [c for c in conns if c.topic in wanted]
            if not conns:
                return
        try:
            for conn, stamp, data in self._reader.messages(connections=conns):
                yield conn.topic, conn.msgtype, stamp, data
        except BagError:
            raise
        except Exception as exc:
            raise BagError(f"{self.path}: cannot read messages ({type(exc).__name__}: {exc}); "
                           f"if the recorder was killed, run: pi2aan-bag-recover {self.path}") from None

    def messages(self, topics: Iterable[str] | None = None) -> Iterator[tuple[str, int, Any]]:
        """(topic, bag stamp ns, deserialised rosbags message)."""
        store = typestore()
        for topic, msgtype, stamp, data in self.raw(topics):
            try:
                msg = store.deserialize_cdr(data, msgtype)
            except Exception as exc:
                raise BagError(f"{self.path}: a {msgtype} message on {topic} cannot be decoded: {exc}") from None
            yield topic, stamp, msg

    def close(self) -> None:
        from rosbags.rosbag2 import ReaderError

        try:
            self._reader.close()
        except (ReaderError, OSError):  # not open (a failed open), or the file went away
            pass

    def __enter__(self) -> BagReader:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def bag_files(path: str | Path, check: bool = True) -> list[Path]:
    """The MCAP files of a bag directory as its metadata.yaml lists them, each checked to exist and
    (``check``) to be intact (session_bag.integrity: its CRCs, or else every chunk); a bad bag raises
    one BagError naming the file, a damaged one a :class:`DamagedBagError`."""
    path = Path(path)
    if not path.exists():
        raise BagError(f"{path}: no such bag")
    if not path.is_dir():
        raise BagError(f"{path}: expected a rosbag2 bag directory (metadata.yaml + .mcap files), got a file")
    meta = path / METADATA
    if not meta.exists():
        hint = f"; it has .mcap files: run pi2aan-bag-recover {path}" if any(path.glob("*.mcap")) else ""
        raise BagError(f"{meta}: missing, {path} is not a rosbag2 bag{hint}")
    try:
        data = yaml.load(meta.read_text(), Loader=YAML_LOADER)
    except (yaml.YAMLError, UnicodeDecodeError) as exc:
        raise BagError(f"{meta}: not valid YAML ({exc.__class__.__name__})") from None
    if not isinstance(data, dict) or "rosbag2_bagfile_information" not in data:
        raise BagError(f"{meta}: not rosbag2 metadata (no 'rosbag2_bagfile_information')")
    info = data["rosbag2_bagfile_information"]
    bag_storage(path, info)
    files = info.get("relative_file_paths") or []
    paths = [path / str(rel) for rel in (files if isinstance(files, list) else [])]
    damages: list[Damage] = unlisted_files(path, paths)
    for fp in paths:
        if not fp.is_file():
            raise DamagedBagError(path, paths, [Damage(fp, "listed in metadata.yaml but missing", 0)])
        if check:
            damages += check_file(fp).damages
        else:
            with open(fp, "rb") as fh:
                if fh.read(len(MAGIC)) != MAGIC:
                    damages.append(Damage(fp, "not an MCAP file (it does not start with the MCAP magic)", 0))
    if damages:
        raise DamagedBagError(path, paths, damages)
    return paths


def bag_storage(path: Path, info: Any = None) -> None:
    """Refuse a bag whose metadata.yaml names a storage other than MCAP (a sqlite3 bag is valid,
    only not ours to read): UnsupportedStorageError, a usage error, never "damaged"."""
    if info is None:
        try:
            info = yaml.load((path / METADATA).read_text(), Loader=YAML_LOADER)["rosbag2_bagfile_information"]
        except (OSError, UnicodeDecodeError, yaml.YAMLError, KeyError, TypeError):
            return  # no readable metadata: the readers and recover say so themselves
    storage = info.get("storage_identifier", "mcap") if isinstance(info, dict) else "mcap"
    if storage != "mcap":
        raise UnsupportedStorageError(
            f"{path / METADATA}: unsupported storage {str(storage)!r}; expected a rosbag2 bag on MCAP "
            f"(storage_identifier: mcap), e.g. converted with: rosbags-convert --src {path} --dst {path}-mcap "
            "--dst-storage mcap")


def unlisted_files(path: Path, listed: list[Path]) -> list[Damage]:
    """The .mcap files in the bag directory that metadata.yaml does not list: the file a killed
    recorder had open (metadata.yaml is rewritten after each file closes). Their data is not lost:
    pi2aan-bag-recover adds what is intact of them, so a reader says so rather than "missing"."""
    if being_written(path):  # a live writer's open file: the closed ones are the bag so far
        return []
    known = {p.name for p in listed}
    out = []
    for fp in sorted(path.glob("*.mcap")):
        if fp.name in known or not fp.is_file():
            continue
        closed = check_file(fp).ok
        state = "closed" if closed else "unclosed (no footer: its writer was killed)"
        out.append(Damage(fp, f"{UNLISTED}, {state}, {fp.stat().st_size} bytes of recorded data", 0))
    return out


def custom_data(path: str | Path) -> dict[str, str]:
    """metadata.yaml's ``custom_data`` (``pi2aan_recovered``: what pi2aan-bag-recover left out)."""
    try:
        data = yaml.load((Path(path) / METADATA).read_text(), Loader=YAML_LOADER)
        custom = data["rosbag2_bagfile_information"].get("custom_data") or {}
    except (OSError, yaml.YAMLError, KeyError, TypeError, AttributeError):
        return {}
    return {str(k): str(v) for k, v in custom.items()} if isinstance(custom, dict) else {}


def open_bag(path: str | Path) -> BagReader:
    """Open a bag directory with rosbags' reader; a bad bag raises one BagError naming the file."""
    path = Path(path)
    bag_files(path)
    from rosbags.rosbag2 import Reader

    try:
        reader = Reader(path)
        reader.open()
    except Exception as exc:
        raise BagError(f"{path}: cannot open bag ({type(exc).__name__}: {exc}); "
                       f"if the recorder was killed, run: pi2aan-bag-recover {path}") from None
    return BagReader(path, reader)
