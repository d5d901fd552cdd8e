"""The extraction cache (srm_cosim.fmi.cache): only what runs here is extracted, once per FMU
content, shared by concurrent processes, checked at every use, bounded in size."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

from srm_cosim.fmi import cache, fmu
from srm_cosim.locations import PACKAGE, cache_dir


@pytest.fixture()
def store(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    """A cache of the test's own, and no per-process memo of an earlier test's extraction."""
    folder = tmp_path / "cache"
    monkeypatch.setenv("SRM_COSIM_CACHE", str(folder))
    monkeypatch.setattr(fmu, "_UNPACKED", {})
    monkeypatch.setattr(fmu, "_UNPACKED_FOR", {})
    return folder


def entries(store: Path) -> list[Path]:
    return sorted(p for p in (store / "fmu").iterdir() if not p.name.startswith("."))


def test_only_the_model_description_this_platforms_binary_and_the_resources(store, plant_fmu):
    folder = Path(fmu.unpacked(plant_fmu))
    assert folder.parent == store / "fmu"
    files = {p.relative_to(folder).as_posix() for p in folder.rglob("*") if p.is_file()}
    with zipfile.ZipFile(plant_fmu) as zf:
        wanted = {n for n in zf.namelist() if cache.members_for(cache.HOST_PLATFORM)(n)}
        assert any(n.startswith("documentation/") for n in zf.namelist())  # there, and left out
    assert files == wanted | {cache.MANIFEST}
    assert f"binaries/{cache.HOST_PLATFORM}/SRMPlant.so" in files
    assert not any(f.startswith(("documentation/", "sources/")) for f in files)
    assert not any(f.startswith("binaries/") and f"/{cache.HOST_PLATFORM}/" not in f for f in files)


def test_a_second_process_takes_the_entry_without_extracting(store, plant_fmu):
    first = fmu.unpacked(plant_fmu)
    stamp = (Path(first) / "modelDescription.xml").stat().st_mtime_ns
    code = f"from srm_cosim.fmi.fmu import unpacked; print(unpacked({str(plant_fmu)!r}))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, env=_env(store))
    assert out.stdout.strip() == first
    assert (Path(first) / "modelDescription.xml").stat().st_mtime_ns == stamp  # not written again
    assert len(entries(store)) == 1


def _env(store: Path) -> dict[str, str]:
    return {**os.environ, "SRM_COSIM_CACHE": str(store), "PYTHONPATH": str(PACKAGE.parent)}


def test_processes_extracting_the_same_fmu_at_once_share_one_entry(store, plant_fmu):
    code = f"from srm_cosim.fmi.fmu import unpacked; print(unpacked({str(plant_fmu)!r}))"
    procs = [
        subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True, env=_env(store))
        for _ in range(4)
    ]
    folders = {p.communicate(timeout=120)[0].strip() for p in procs}
    assert all(p.returncode == 0 for p in procs)
    assert len(folders) == 1
    (only,) = entries(store)
    assert str(only) in folders
    assert cache._valid(only, cache.content_hash(plant_fmu))
    assert not [p for p in (store / "fmu").iterdir() if p.name.startswith(".")]  # the losers' copies gone


def test_the_loser_of_the_rename_discards_its_copy(store, plant_fmu):
    entry = cache.cached_extraction(plant_fmu)
    assert entry is not None
    digest = cache.content_hash(plant_fmu)
    cache._extract_into(plant_fmu, entry.parent, entry, digest, cache.HOST_PLATFORM)  # as a second process would
    assert entries(store) == [entry]
    assert not [p for p in entry.parent.iterdir() if p.name.startswith(".")]
    assert cache._valid(entry, digest)


@pytest.mark.parametrize("damage", ["truncated binary", "missing resource", "no manifest", "bad manifest"])
def test_a_damaged_entry_is_extracted_again(store, plant_fmu, damage):
    entry = cache.cached_extraction(plant_fmu)
    assert entry is not None
    library = entry / "binaries" / cache.HOST_PLATFORM / "SRMPlant.so"
    size = library.stat().st_size
    if damage == "truncated binary":
        library.write_bytes(library.read_bytes()[: size // 2])
    elif damage == "missing resource":
        (entry / "resources" / "machine_data.bin").unlink()
    elif damage == "no manifest":
        (entry / cache.MANIFEST).unlink()
    else:
        (entry / cache.MANIFEST).write_text("{")
    assert not cache._valid(entry, cache.content_hash(plant_fmu))
    again = cache.cached_extraction(plant_fmu)
    assert again == entry
    assert library.stat().st_size == size
    assert (entry / "resources" / "machine_data.bin").is_file()
    assert cache._valid(entry, cache.content_hash(plant_fmu))


def test_an_fmu_changed_on_disk_gets_its_own_entry(store, tmp_path, plant_fmu, controller_fmu):
    path = tmp_path / "Model.fmu"
    shutil.copyfile(plant_fmu, path)
    first = cache.cached_extraction(path)
    stat = path.stat()
    shutil.copyfile(controller_fmu, path)  # other content, then the old times back
    os.utime(path, ns=(stat.st_atime_ns, stat.st_mtime_ns))
    second = cache.cached_extraction(path)
    assert first is not None and second is not None and first != second
    assert (second / "binaries" / cache.HOST_PLATFORM / "DPTCController.so").is_file()
    assert json.loads((second / cache.MANIFEST).read_text())["sha256"] == cache.content_hash(controller_fmu)


def test_the_least_recently_used_entries_go_beyond_the_bound(store, monkeypatch, plant_fmu, controller_fmu, tmp_path):
    monkeypatch.setattr(cache, "GRACE_S", 0.0)
    copy = tmp_path / "Copy.fmu"
    shutil.copyfile(controller_fmu, copy)
    with zipfile.ZipFile(copy, "a") as zf:
        zf.writestr("resources/extra.txt", "another content, so another entry")
    old, middle, new = (cache.cached_extraction(path) for path in (controller_fmu, copy, plant_fmu))
    assert old is not None and middle is not None and new is not None
    os.utime(old / cache.MANIFEST, (1e9, 1e9))  # used long ago
    os.utime(middle / cache.MANIFEST, (1.5e9, 1.5e9))
    removed = cache.evict(store / "fmu", cache._size(middle) + cache._size(new) + 1)
    assert removed == [old]
    assert not old.exists() and middle.exists() and new.exists()
    assert cache.evict(store / "fmu", cache._size(new)) == [middle]


def test_an_entry_in_use_is_not_evicted_within_the_grace_period(store, plant_fmu, controller_fmu):
    plant = cache.cached_extraction(plant_fmu)
    controller = cache.cached_extraction(controller_fmu)
    assert cache.evict(store / "fmu", 0) == []  # both used just now
    assert plant is not None and plant.exists() and controller is not None and controller.exists()


def test_the_bound_is_kept_after_an_extraction(store, monkeypatch, plant_fmu, controller_fmu):
    monkeypatch.setattr(cache, "GRACE_S", 0.0)
    monkeypatch.setenv("SRM_COSIM_CACHE_MB", "1")  # smaller than either entry: only the newest stays
    cache.cached_extraction(controller_fmu)
    newest = cache.cached_extraction(plant_fmu)
    assert entries(store) == [newest]


def test_the_cache_off_extracts_per_process(monkeypatch, plant_fmu):
    monkeypatch.setenv("SRM_COSIM_CACHE", "off")
    monkeypatch.setattr(fmu, "_UNPACKED", {})
    assert cache_dir() is None
    folder = Path(fmu.unpacked(plant_fmu))
    try:
        assert (folder / "modelDescription.xml").is_file()
        assert not (folder / "documentation").exists()
    finally:
        shutil.rmtree(folder, ignore_errors=True)


def test_an_unwritable_cache_falls_back_to_a_process_copy(tmp_path, monkeypatch, plant_fmu):
    blocker = tmp_path / "file"
    blocker.write_text("a file where the cache folder would be")
    monkeypatch.setenv("SRM_COSIM_CACHE", str(blocker / "cache"))
    monkeypatch.setattr(fmu, "_UNPACKED", {})
    folder = Path(fmu.unpacked(plant_fmu))
    assert (folder / "modelDescription.xml").is_file()
    shutil.rmtree(folder, ignore_errors=True)


def test_the_cache_folder_follows_the_platform(monkeypatch, tmp_path):
    monkeypatch.delenv("SRM_COSIM_CACHE", raising=False)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    if sys.platform.startswith("linux"):
        assert cache_dir() == tmp_path / "srm-cosim"
    monkeypatch.setenv("SRM_COSIM_CACHE", "~/elsewhere")
    assert cache_dir() == Path.home() / "elsewhere"


def test_a_read_only_cache_is_still_used(store, plant_fmu, monkeypatch):
    entry = cache.cached_extraction(plant_fmu)

    def refused(*args, **kwargs):
        raise PermissionError("read-only")

    monkeypatch.setattr(cache.os, "utime", refused)
    assert cache.cached_extraction(plant_fmu) == entry
