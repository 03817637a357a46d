"""The linux64 binaries inside the FMUs load on old distributions: every versioned glibc
symbol they import (`objdump -T`, read here from the binary inside each FMU) is of glibc 2.17
or older (CentOS / RHEL 7 and every distribution since). `cargo xtask dist` links them with
cargo-zigbuild for x86_64-unknown-linux-gnu.2.17.

The FMUs are built by `cargo xtask dist --examples` (dist/ and <target>/test-fmus/); a missing
FMU fails the tests.
"""

import re
import subprocess
import zipfile

import pytest

from conftest import ROOT, built_fmu_path

OLDEST = (2, 17)
FMUS = [ROOT / "dist" / f"{n}.fmu" for n in ("teleop_controller", "master_arm", "chula3", "operator")]


def versions(so_bytes, tmp_path):
    so = tmp_path / "lib.so"
    so.write_bytes(so_bytes)
    out = subprocess.run(["objdump", "-T", str(so)], capture_output=True, text=True, check=True).stdout
    found = {tuple(int(x) for x in v.split(".")) for v in re.findall(r"\bGLIBC_([0-9]+(?:\.[0-9]+)+)\b", out)}
    return found, out


@pytest.mark.parametrize("fmu", FMUS + [built_fmu_path("dahlquist")], ids=lambda p: p.stem)
def test_the_linux64_binary_needs_glibc_2_17_at_most(fmu, tmp_path):
    if not fmu.is_file():
        pytest.fail(f"{fmu} is missing: build it with `cargo xtask dist --examples`")
    with zipfile.ZipFile(fmu) as z:
        name = next(n for n in z.namelist() if n.startswith("binaries/linux64/") and n.endswith(".so"))
        found, listing = versions(z.read(name), tmp_path)
    assert found, f"{name}: no versioned glibc symbol at all?\n{listing[:2000]}"
    newest = max(found)
    assert newest <= OLDEST, f"{fmu.name}: {name} needs GLIBC_{'.'.join(map(str, newest))}"
    # Imported from glibc's libraries only: libc, libm, libdl, libpthread, ld-linux, libgcc_s.
    needed = subprocess.run(["objdump", "-p", str(tmp_path / "lib.so")], capture_output=True, text=True).stdout
    libs = set(re.findall(r"NEEDED\s+(\S+)", needed))
    assert libs <= {"libc.so.6", "libm.so.6", "libdl.so.2", "libpthread.so.0", "ld-linux-x86-64.so.2",
                    "libgcc_s.so.1", "librt.so.1"}, libs
