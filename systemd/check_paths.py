#!/usr/bin/env python3
"""Checks that every absolute path the shipped configs use exists on an installed trailer.

Each path named in firmware-config (acquire.toml [record].dir, process.toml [store].path) must be
created at boot by driveby-tmpfiles.conf or by a StateDirectory/RuntimeDirectory of the unit that
uses it, and that unit must be allowed to write there (ReadWritePaths or its own state/runtime
directory). Run by systemd/verify.sh; exits 1 naming each path that would be missing or read-only.

Usage: check_paths.py SYSTEMD_DIR FIRMWARE_CONFIG_DIR
"""

import sys
import tomllib
from pathlib import PurePosixPath as P


def unit_settings(path):
    """Key -> list of values of a unit file's [Service] section (repeated keys accumulate)."""
    out, section = {}, None
    for raw in open(path, encoding="utf-8"):
        line = raw.strip()
        if not line or line.startswith("#"):
            continue
        if line.startswith("["):
            section = line
            continue
        if section == "[Service]" and "=" in line:
            key, value = line.split("=", 1)
            out.setdefault(key.strip(), []).extend(value.split())
    return out


def tmpfiles_dirs(path):
    dirs = set()
    for raw in open(path, encoding="utf-8"):
        fields = raw.split()
        if len(fields) >= 2 and fields[0] in ("d", "D", "v", "q", "Q"):
            dirs.add(P(fields[1]))
    return dirs


def unit_dirs(settings):
    """Folders a unit gets from systemd itself, writable by it."""
    dirs = set()
    for key, base in (("StateDirectory", "/var/lib"), ("RuntimeDirectory", "/run")):
        for name in settings.get(key, []):
            dirs.add(P(base) / name)
    return dirs


def inside(path, parents):
    return any(path == p or p in path.parents for p in parents)


def main(systemd_dir, config_dir):
    tmpfiles = tmpfiles_dirs(f"{systemd_dir}/driveby-tmpfiles.conf")
    with open(f"{config_dir}/acquire.toml", "rb") as f:
        acquire = tomllib.load(f)
    with open(f"{config_dir}/process.toml", "rb") as f:
        process = tomllib.load(f)
    # (unit, what, folder that must exist)
    needed = [
        ("driveby-acquire.service", "acquire.toml [record].dir", P(acquire["record"]["dir"])),
        ("driveby-process.service", "process.toml [store].path", P(process["store"]["path"]).parent),
    ]
    failures = 0
    for unit, what, folder in needed:
        if not folder.is_absolute():
            print(f"paths: {what} = {folder} is relative; the units run from / FAILED")
            failures += 1
            continue
        settings = unit_settings(f"{systemd_dir}/{unit}")
        own = unit_dirs(settings)
        created = folder in tmpfiles or folder in own
        writable = inside(folder, own | {P(p.lstrip("-")) for p in settings.get("ReadWritePaths", [])})
        if created and writable:
            print(f"paths: {what} = {folder}: created and writable for {unit} ok")
            continue
        failures += 1
        if not created:
            print(f"paths: {what} = {folder} is created by neither driveby-tmpfiles.conf nor {unit} FAILED")
        if not writable:
            print(f"paths: {what} = {folder} is not writable for {unit} FAILED")
    return 1 if failures else 0


if __name__ == "__main__":
    if len(sys.argv) != 3:
        print(__doc__.strip().splitlines()[-1], file=sys.stderr)
        sys.exit(64)
    sys.exit(main(sys.argv[1], sys.argv[2]))
