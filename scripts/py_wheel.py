"""Packs an already built extension module and the package's Python sources into a wheel.

    python3 scripts/py_wheel.py TARGET/PROFILE/libcrisp_py.so OUT_DIR

`bash scripts/python.sh` builds the release wheel with maturin, which builds crisp_py on its own
and so resolves its dependencies' features apart from the workspace's: from a warm workspace
build that recompiles about 120 crates. The test script instead takes the `libcrisp_py.so` that
its workspace build already made (same features, so nothing is rebuilt) and packs it here with
the metadata of `crates/crisp_py/pyproject.toml`, into a wheel of the same name and contents
that pip installs the same way. Prints the wheel's path.
"""

from __future__ import annotations

import base64
import hashlib
import pathlib
import re
import sys
import sysconfig
import tomllib
import zipfile

ROOT = pathlib.Path(__file__).resolve().parents[1]
CRATE = ROOT / "crates" / "crisp_py"


def version() -> str:
    text = (ROOT / "Cargo.toml").read_text()
    section = text.split("[workspace.package]", 1)[1]
    match = re.search(r'^version\s*=\s*"([^"]+)"', section, re.M)
    if not match:
        raise SystemExit("py_wheel: no version in [workspace.package] of Cargo.toml")
    return match.group(1)


def metadata(project: dict, ver: str) -> str:
    lines = [
        "Metadata-Version: 2.1",
        f"Name: {project['name']}",
        f"Version: {ver}",
        f"Summary: {project['description']}",
        f"License: {project['license']['text']}",
        f"Requires-Python: {project['requires-python']}",
    ]
    lines += [f"Requires-Dist: {d}" for d in project["dependencies"]]
    for extra, deps in project.get("optional-dependencies", {}).items():
        lines.append(f"Provides-Extra: {extra}")
        lines += [f"Requires-Dist: {d} ; extra == '{extra}'" for d in deps]
    return "\n".join(lines) + "\n"


def record_line(name: str, data: bytes) -> str:
    digest = base64.urlsafe_b64encode(hashlib.sha256(data).digest()).rstrip(b"=").decode()
    return f"{name},sha256={digest},{len(data)}"


def main() -> None:
    if len(sys.argv) != 3:
        raise SystemExit(__doc__)
    so, out = pathlib.Path(sys.argv[1]), pathlib.Path(sys.argv[2])
    if not so.is_file():
        raise SystemExit(f"py_wheel: {so}: no such file (build the workspace first)")
    pyproject = tomllib.loads((CRATE / "pyproject.toml").read_text())
    project = pyproject["project"]
    package, module = pyproject["tool"]["maturin"]["module-name"].split(".")
    ver = version()
    platform = sysconfig.get_platform().replace("-", "_").replace(".", "_")
    tag = f"cp310-abi3-{platform}"
    dist = f"{project['name']}-{ver}"
    files: list[tuple[str, bytes]] = []
    for source in sorted((CRATE / pyproject["tool"]["maturin"]["python-source"] / package).glob("*.py")):
        files.append((f"{package}/{source.name}", source.read_bytes()))
    files.append((f"{package}/{module}.abi3.so", so.read_bytes()))
    files.append((f"{dist}.dist-info/METADATA", metadata(project, ver).encode()))
    wheel = f"Wheel-Version: 1.0\nGenerator: crisp-workbench py_wheel.py\nRoot-Is-Purelib: false\nTag: {tag}\n"
    files.append((f"{dist}.dist-info/WHEEL", wheel.encode()))
    record_name = f"{dist}.dist-info/RECORD"
    record = "\n".join([record_line(n, d) for n, d in files] + [f"{record_name},,"]) + "\n"
    files.append((record_name, record.encode()))
    out.mkdir(parents=True, exist_ok=True)
    path = out / f"{dist}-{tag}.whl"
    tmp = path.with_suffix(".whl.tmp")
    with zipfile.ZipFile(tmp, "w", compression=zipfile.ZIP_DEFLATED) as z:
        for name, data in files:
            info = zipfile.ZipInfo(name, date_time=(2020, 1, 1, 0, 0, 0))
            info.external_attr = (0o755 if name.endswith(".so") else 0o644) << 16
            info.compress_type = zipfile.ZIP_DEFLATED
            z.writestr(info, data)
    tmp.replace(path)
    print(path)


if __name__ == "__main__":
    main()
