"""The currents-h header compiles as C99 and C++17 with every warning an error, and a C
program built on it prints back exactly the tables of the CSV export (§6.4.3)."""

import shutil
import subprocess

import numpy as np
import pytest
from cdu_calibration import cdu_calibration
from export_readers import read_currents_csv
from numpy.testing import assert_allclose

from ripplelab.sim.ptd.exports import Alignment, export_calibration

CFLAGS = ["-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic"]
CXXFLAGS = ["-std=c++17", "-Wall", "-Wextra", "-Werror", "-pedantic"]

PRINT_TABLES = r"""
#include <stdio.h>
#include "tables.h"
int main(void) {
    int s, e, p;
    printf("%d %d\n", PTD_N_SETPOINTS, PTD_N_ENC);
    for (s = 0; s < PTD_N_SETPOINTS; ++s) {
        printf("T %.9g\n", (double)ptd_tau_ref_Nm[s]);
        for (e = 0; e < PTD_N_ENC; ++e) {
            for (p = 0; p < 3; ++p) {
                printf("%.9g %u ", (double)ptd_i_ref_A[s][e][p], (unsigned)ptd_i_ref_adc[s][e][p]);
            }
            printf("\n");
        }
    }
    return 0;
}
"""


@pytest.fixture(scope="module")
def cal():
    return cdu_calibration()[0]


def _cc(compiler: str) -> str:
    path = shutil.which(compiler)
    assert path, f"{compiler} is needed to check the C header"
    return path


def _build(tmp_path, compiler, flags, source: str, name: str, *, link: bool):
    src = tmp_path / name
    src.write_text(source)
    out = tmp_path / (name + (".bin" if link else ".o"))
    lang = ["-x", "c++"] if compiler == "g++" else []
    cmd = [_cc(compiler), *flags, *lang, str(src), "-o", str(out)]
    if not link:
        cmd.insert(1, "-c")
    return subprocess.run(cmd, capture_output=True, text=True, cwd=tmp_path), out


@pytest.mark.parametrize("al", [Alignment(), Alignment(offset_deg=90.0, reverse=True)])
def test_a_c_program_reads_back_the_csv_tables(tmp_path, cal, al):
    export_calibration(cal, "currents-h", tmp_path / "tables.h", alignment=al)
    taus, I, C = read_currents_csv(
        export_calibration(cal, "currents-csv", tmp_path / "t.csv", alignment=al)
    )
    done, exe = _build(tmp_path, "gcc", CFLAGS, PRINT_TABLES, "print.c", link=True)
    assert done.returncode == 0, done.stderr
    lines = subprocess.run([str(exe)], capture_output=True, text=True, check=True).stdout.split(
        "\n"
    )
    n_sp, n = (int(v) for v in lines[0].split())
    assert (n_sp, n) == I.shape[:2]
    got_I, got_C, got_T = [], [], []
    for line in lines[1:]:
        if line.startswith("T "):
            got_T.append(float(line[2:]))
        elif line.strip():
            v = line.split()
            got_I.append([float(x) for x in v[0::2]])
            got_C.append([int(x) for x in v[1::2]])
    assert_allclose(got_T, taus)
    assert_allclose(np.reshape(got_I, I.shape), I, rtol=1e-6, atol=1e-6)  # float32 tables
    assert np.array_equal(np.reshape(got_C, C.shape), C)


@pytest.mark.parametrize(
    "compiler, flags", [("gcc", CFLAGS), ("g++", CXXFLAGS)], ids=["c99", "c++17"]
)
def test_the_header_compiles_in_a_unit_that_only_includes_it(tmp_path, cal, compiler, flags):
    """Unused static tables, a double include: no warning in either language."""
    export_calibration(cal, "currents-h", tmp_path / "tables.h")
    unit = '#include "tables.h"\n#include "tables.h"\nint ptd_unit_marker(void);\n'
    unit += "int ptd_unit_marker(void) { return PTD_N_ENC; }\n"
    done, _ = _build(tmp_path, compiler, flags, unit, "unit.c", link=False)
    assert done.returncode == 0, done.stderr
    done, _ = _build(tmp_path, compiler, flags, PRINT_TABLES, "print2.c", link=False)
    assert done.returncode == 0, done.stderr


def test_the_compiler_check_rejects_a_bare_1f(tmp_path):
    """``{1f}`` is not a C float constant: the check above would catch it."""
    bad = "static const float x[1] = {1f};\nfloat y(void);\nfloat y(void) { return x[0]; }\n"
    done, _ = _build(tmp_path, "gcc", CFLAGS, bad, "bad.c", link=False)
    assert done.returncode != 0
