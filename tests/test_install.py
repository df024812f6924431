"""The install a run records, and the constraints file that reproduces the numeric stack of the committed runs."""

import re
from pathlib import Path

from safe_curricula.experiment.install import PACKAGES, current_install, differences

ROOT = Path(__file__).resolve().parents[1]


def _canonical(name: str) -> str:
    return re.sub(r"[-_.]+", "-", name).lower()


def test_the_constraints_file_pins_every_package_a_run_records_exactly():
    lines = [line.split("#")[0].strip() for line in (ROOT / "constraints" / "numerics.txt").read_text().splitlines()]
    pins = dict(line.split("==") for line in lines if line)
    assert all(re.fullmatch(r"[0-9][0-9a-z.]*", version) for version in pins.values()), pins
    recorded = {_canonical(name) for name in PACKAGES} - {"safe-curricula"}
    assert recorded <= {_canonical(name) for name in pins}


def test_the_differences_of_two_installs_name_what_changed():
    install = current_install()
    assert differences(install, install) == []
    newer = {**install, "python": "9.9.9", "packages": {**install["packages"], "numpy": "9.0", "extra": "1.0"}}
    assert differences(install, newer) == [f"python {install['python']} -> 9.9.9", "extra None -> 1.0",
                                           f"numpy {install['packages']['numpy']} -> 9.0"]
