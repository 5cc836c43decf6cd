"""The strains chapter's study module: what each section needs (SECTIONS) on folders of other shapes, the noise
floor of the recovery check against the chi distribution, the glance rows of a folder without gauges."""

import shutil
from types import SimpleNamespace

import numpy as np
import pandas as pd
import pytest
from scipy import stats

from wlppm import data
from wlppm.study import report
from wlppm.study import strains as study

REQUIRED = ("metadata.json", "stations.csv", "profiles.csv")


def test_required_files_only_skips_every_folder_section(folder):
    for f in folder.iterdir():
        if f.name not in REQUIRED:
            f.unlink()
    d = data.load(folder)
    avail = report.availability(d, study.SECTIONS.values())
    assert not avail["runs"].any()
    assert avail.set_index("section").loc["gauges", "missing"] == "`fwd.csv`; `strains.csv`"
    rows = study.glance_rows(d)  # no section ran: the rows say so, and the table still builds
    assert {r["book"] for r in rows} == {study.NOT_RUN}
    report.glance(rows)


def test_one_wheel_path_skips_only_the_suspension_comparison(captif):
    one = SimpleNamespace(files=captif.files, wheel_paths=["north"], path_info=lambda p: {"suspension": "steel"})
    runs = {k: not s.missing(one) for k, s in study.SECTIONS.items()}
    assert runs == {"fwd": True, "influence": True, "gauges": True, "suspensions": False, "loop": True}
    missing = study.SECTIONS["suspensions"].missing(one)
    assert "2 wheel paths (the folder has 1)" in missing and "a wheel path with the air suspension" in missing


def test_paper_figure_follows_the_suspension_not_the_path_name():
    # seed paper Figs. 10-15: asphalt, basecourse, subgrade; the air path first, then the steel one
    assert [study.PAPER_FIGURE[(g, s)] for g in study.GAUGES for s in ("air", "steel")] == list(range(10, 16))


def test_noise_floor_of_a_constant_noise_is_the_chi_distribution():
    sd, n = 40.0, 400
    d = SimpleNamespace(metadata={"synthetic": {"generator": "wlppm.synthetic.write_dataset"}})
    rng = np.random.default_rng(3)
    table = pd.DataFrame({"gauge": "basecourse_vertical", "reading": sd * rng.standard_normal(n),
                          "stress_dependent_dynamic": 0.0, "layered_elastic_dynamic": 0.0})
    noise = study.generator_noise(d)
    assert noise["reading_ue"]["basecourse_vertical"] == sd  # the generator's stated reading noise
    check = study.noise_floor_check(d, table).iloc[0]
    # predictions of 0 strain: the gauge-factor error vanishes and the RMSE of n draws is sd * sqrt(chi2_n / n)
    lo, hi = sd * np.sqrt(stats.chi2.ppf([0.025, 0.975], n) / n)
    assert check["floor"] == pytest.approx(sd, rel=0.01)
    assert (check["lo"], check["hi"]) == pytest.approx((lo, hi), rel=0.01)
    assert check["covers"] == (lo <= check["rmse"] <= hi)
    assert study.noise_floor_check(SimpleNamespace(metadata={}), table) is None  # not the generator's folder
