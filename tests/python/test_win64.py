"""The FMUs' win64 binaries under Wine: the four FMUs of dist/ loaded and stepped by the runner
cross-built for Windows (`target/x86_64-pc-windows-gnu/release/teleop-cosim.exe`, built by the
test command), in a Wine prefix of the test's own, and the closed loop compared bit for bit
with the same runner on Linux.

Debian 12's Wine 8.0 lacks bcryptprimitives.dll (ProcessPrng, which Rust's standard library
imports on Windows and every Windows 10+ has); the prefix gets the stand-in built here from
tests/win64/bcryptprimitives.c. It never goes into an FMU.
"""

import os
import pathlib
import shutil
import subprocess
import zipfile

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]
TARGET = pathlib.Path(os.environ.get("CARGO_TARGET_DIR", ROOT / "target"))
DIST = ROOT / "dist"
FMUS = ["teleop_controller", "master_arm", "chula3", "operator"]
RUNNER_EXE = TARGET / "x86_64-pc-windows-gnu" / "release" / "teleop-cosim.exe"
RUNNER = TARGET / "release" / "teleop-cosim"
# Debian's wine64 package keeps its binary off the PATH.
WINE = shutil.which("wine64") or "/usr/lib/wine/wine64"
MINGW_GCC = "x86_64-w64-mingw32-gcc"


def windows_path(p: pathlib.Path) -> str:
    """The path as a Windows program sees it: Wine maps the Linux root to drive Z:."""
    return "Z:" + str(p.resolve()).replace("/", "\\")


@pytest.fixture(scope="module")
def wine(tmp_path_factory):
    """Runs a Windows program headless in a fresh prefix with the stand-in DLL."""
    for what, path in [("Wine (Debian: wine64)", WINE), ("MinGW-w64 (Debian: gcc-mingw-w64-x86-64)", shutil.which(MINGW_GCC))]:
        if not path or not os.access(path, os.X_OK):
            pytest.fail(f"{what} is missing: scripts/setup.sh installs it")
    if not RUNNER_EXE.is_file():
        pytest.fail(f"{RUNNER_EXE} is missing: cargo build --release --target x86_64-pc-windows-gnu -p cosim --bin teleop-cosim")
    prefix = tmp_path_factory.mktemp("wineprefix")
    env = dict(os.environ)
    env.pop("DISPLAY", None)
    env.update(
        WINEPREFIX=str(prefix),
        WINEDEBUG="-all",
        # No Mono or Gecko installers (they would ask on a display): neither is needed.
        WINEDLLOVERRIDES="mscoree,mshtml=",
        WINEARCH="win64",
    )
    r = subprocess.run([WINE, "wineboot", "-i"], env=env, capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, f"wineboot failed:\n{r.stderr}"
    subprocess.run([str(pathlib.Path(WINE).parent / "wineserver"), "-w"], env=env, timeout=300)
    system32 = prefix / "drive_c" / "windows" / "system32"
    assert system32.is_dir(), f"no system32 in the new prefix {prefix}"
    dll = system32 / "bcryptprimitives.dll"
    src = ROOT / "tests" / "win64" / "bcryptprimitives.c"
    r = subprocess.run([MINGW_GCC, "-shared", "-O2", "-o", str(dll), str(src), "-ladvapi32"], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr

    def run(*args, timeout=600):
        return subprocess.run([WINE, *map(str, args)], env=env, capture_output=True, text=True, timeout=timeout, cwd=ROOT)

    yield run
    subprocess.run([str(pathlib.Path(WINE).parent / "wineserver"), "-k"], env=env)


def test_every_fmu_carries_linux64_and_win64_binaries_stripped():
    for name in FMUS:
        # Both binaries without their debug information (dist/debug/ keeps it): at most 3 MB.
        size = (DIST / f"{name}.fmu").stat().st_size
        assert size <= 3_000_000, (name, size)
        for platform, ext in [("linux64", "so"), ("win64", "dll")]:
            assert (DIST / "debug" / platform / f"{name}.{ext}.debug").is_file(), (name, platform)
        with zipfile.ZipFile(DIST / f"{name}.fmu") as z:
            names = set(z.namelist())
            assert f"binaries/linux64/{name}.so" in names, (name, sorted(names))
            assert f"binaries/win64/{name}.dll" in names, (name, sorted(names))
            dll = z.read(f"binaries/win64/{name}.dll")
            assert dll[:2] == b"MZ", name


def test_the_win64_dlls_import_only_system_dlls():
    # What a stock Windows 10+ has: no MinGW runtime (libgcc, libwinpthread) beside the FMU.
    system = {"kernel32.dll", "ntdll.dll", "msvcrt.dll", "ws2_32.dll", "advapi32.dll", "userenv.dll", "bcryptprimitives.dll", "api-ms-win-core-synch-l1-2-0.dll"}
    for name in FMUS:
        with zipfile.ZipFile(DIST / f"{name}.fmu") as z:
            dll = z.read(f"binaries/win64/{name}.dll")
        imports = {s.lower() for s in dll_imports(dll)}
        assert imports, name
        assert imports <= system, (name, sorted(imports - system))


def dll_imports(pe: bytes):
    """The DLL names of a PE file's import directory (a small reader: no objdump needed)."""
    import struct

    pe_off = struct.unpack_from("<I", pe, 0x3C)[0]
    assert pe[pe_off : pe_off + 4] == b"PE\0\0"
    n_sections = struct.unpack_from("<H", pe, pe_off + 6)[0]
    opt_size = struct.unpack_from("<H", pe, pe_off + 20)[0]
    opt = pe_off + 24
    assert struct.unpack_from("<H", pe, opt)[0] == 0x20B, "not PE32+"
    import_rva = struct.unpack_from("<I", pe, opt + 120)[0]
    sections = []
    for i in range(n_sections):
        s = opt + opt_size + 40 * i
        vsize, va, rawsize, raw = struct.unpack_from("<IIII", pe, s + 8)
        sections.append((va, max(vsize, rawsize), raw))

    def at(rva):
        for va, size, raw in sections:
            if va <= rva < va + size:
                return rva - va + raw
        raise ValueError(f"RVA {rva:#x} in no section")

    out, d = [], at(import_rva)
    while True:
        name_rva = struct.unpack_from("<I", pe, d + 12)[0]
        if name_rva == 0:
            return out
        n = at(name_rva)
        out.append(pe[n : pe.index(b"\0", n)].decode())
        d += 20


def test_the_closed_loop_on_win64_under_wine_equals_linux64_bit_for_bit(wine, tmp_path):
    # 60 s of the paper's general motion, every output of the four FMUs and the runner's
    # true-pose errors, in the shortest exact decimal form: equal text is equal bits.
    scenario = ROOT / "cosim" / "data" / "scenarios" / "general_gp1.json"
    linux_csv, win_csv = tmp_path / "linux.csv", tmp_path / "win64.csv"
    r = subprocess.run([str(RUNNER), "run", str(scenario), "--stop", "60", "--out", str(linux_csv)], capture_output=True, text=True, cwd=ROOT)
    assert r.returncode in (0, 1) and linux_csv.is_file(), r.stderr
    r = wine(RUNNER_EXE, "run", windows_path(scenario), "--stop", "60", "--out", windows_path(win_csv))
    assert win_csv.is_file(), f"the Windows runner wrote nothing (exit {r.returncode}):\n{r.stdout}\n{r.stderr}"
    a, b = linux_csv.read_text().splitlines(), win_csv.read_text().splitlines()
    assert a[0] == b[0], "the columns differ"
    assert len(a) == len(b) == 60_001 + 1, (len(a), len(b))
    names = a[0].split(",")
    for row, (la, lb) in enumerate(zip(a, b)):
        if la != lb:
            for name, x, y in zip(names, la.split(","), lb.split(",")):
                assert x == y, f"first difference at row {row} (t = {la.split(',')[0]} s), {name}: linux64 {x}, win64 {y}"


def ssp_with_garbage_resource(out: pathlib.Path) -> pathlib.Path:
    """dist/teleop.ssp with master_arm.fmu's resources/master_arm.json replaced by garbage."""
    import io

    def rewrite(data: bytes, replace) -> bytes:
        buf = io.BytesIO()
        with zipfile.ZipFile(io.BytesIO(data)) as src, zipfile.ZipFile(buf, "w", zipfile.ZIP_DEFLATED) as dst:
            for item in src.infolist():
                dst.writestr(item.filename, replace(item.filename, src.read(item.filename)))
        return buf.getvalue()

    def in_fmu(name, data):
        return b"garbage {" if name == "resources/master_arm.json" else data

    def in_ssp(name, data):
        return rewrite(data, in_fmu) if name.endswith("/master_arm.fmu") else data

    out.write_bytes(rewrite((DIST / "teleop.ssp").read_bytes(), in_ssp))
    return out


def test_a_garbage_resource_file_is_a_clear_error_on_both_platforms(wine, tmp_path):
    # A user's replaced data file is used or refused, never swapped for the compiled-in copy:
    # on Windows too, where the resource URI is file:///C:/... (a drive, not a Unix path).
    ssp = ssp_with_garbage_resource(tmp_path / "garbage.ssp")
    scenario = ROOT / "cosim" / "data" / "scenarios" / "general_gp1.json"
    linux = subprocess.run(
        [str(RUNNER), "run", str(scenario), "--system", str(ssp), "--stop", "0.1", "--out", str(tmp_path / "l.csv")],
        capture_output=True, text=True, cwd=ROOT,
    )
    win = wine(RUNNER_EXE, "run", windows_path(scenario), "--system", windows_path(ssp), "--stop", "0.1", "--out", windows_path(tmp_path / "w.csv"))
    for platform, r in [("linux64", linux), ("win64", win)]:
        assert r.returncode != 0, (platform, r.stdout)
        assert "master_arm.json" in r.stderr and "expected value" in r.stderr, (platform, r.stderr)
        assert "fmi2Instantiate" in r.stderr, (platform, r.stderr)
    assert not (tmp_path / "w.csv").exists() and not (tmp_path / "l.csv").exists()
