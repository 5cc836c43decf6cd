"""The bundled folder is a reconstruction: what the package writes about it (the residuals command, its frames,
the closing chapter's figures) never calls its series measured. The folder's own provenance says
"reconstructed" for every file, which is the independent answer the words are checked against."""

import json
import re

import matplotlib.pyplot as plt
from matplotlib.text import Text

from wlppm.cli import main
from wlppm.study import closing_the_loop as cl
from wlppm.study.observables import OBSERVABLE_FILES, nominal_run, observation
from wlppm.study.residuals import plot_trace, residual_report

MEASURED = re.compile("measured", re.IGNORECASE)


def _statuses(d) -> set:
    return {entry["status"] for entry in d.metadata["provenance"].values()}


def test_the_bundled_folder_is_reconstructed_throughout(captif):
    assert _statuses(captif) == {"reconstructed"}


def test_residuals_command_output_never_says_measured(captif, capsys):
    assert main(["residuals", str(captif.path), "--json", "--permutations", "99", "--alpha", "0.05"]) == 0
    out = capsys.readouterr().out
    doc = json.loads(out)
    assert "residual = data - prediction" in doc["rut_depth"]["sign_convention"]
    assert doc["rut_depth"]["series"] == "rutting.csv (reconstructed)"
    assert not MEASURED.search(out), out[max(0, MEASURED.search(out).start() - 200):][:300]
    assert main(["residuals", str(captif.path), "--observable", "strains", "--permutations", "99"]) == 0
    out = capsys.readouterr().out
    assert "data: strains.csv (reconstructed)" in out and not MEASURED.search(out)


def test_observations_name_the_data_side_data(captif):
    run = nominal_run(captif)
    for observable, file in OBSERVABLE_FILES.items():
        if getattr(captif, file.removesuffix(".csv"), None) is None:
            continue
        obs = observation(captif, observable, run)
        assert list(obs.columns) == ["data", "predicted", "residual"], observable


def _texts(fig) -> list[str]:
    return [t.get_text() for t in fig.findobj(Text) if t.get_text()]


def test_trace_and_correction_figures_label_the_residual_data_minus_model(captif):
    rep = residual_report(captif, "rut_depth", n_permutations=99)
    candidate = rep["trace"].index[0]
    fig, (a, b) = plt.subplots(1, 2)
    plot_trace(captif, rep, candidate, ax=a)
    cl.plot_correction(rep, cl.close_on_candidate(captif, rep, candidate, n_boot=20), candidate, b)
    texts = _texts(fig)
    plt.close(fig)
    assert a.get_ylabel() == b.get_ylabel() == "residual, data − nominal model (mm)"
    assert not [t for t in texts if MEASURED.search(t)]
    legend = next(t for t in texts if t.startswith("traced: "))
    assert not re.search(r"(?<![\w\-])-\d|\d%", legend), legend  # a minus sign and "51 %", as the page writes them
    assert any(f"({captif.label('rutting.csv')})" in t for t in texts)  # the series carries its provenance


def test_a_measured_file_is_said_to_be_measured(folder, capsys):
    """The positive control: the words follow the folder's provenance, so a rutting.csv declared measured is
    called measured, and only that file."""
    meta_path = folder / "metadata.json"
    meta = json.loads(meta_path.read_text())
    meta["provenance"]["rutting.csv"]["status"] = "measured"
    meta_path.write_text(json.dumps(meta))
    assert main(["residuals", str(folder), "--observable", "rut_depth", "--observable", "strains", "--json",
                 "--permutations", "99"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert (doc["rut_depth"]["series"], doc["strains"]["series"]) == ("rutting.csv (measured)",
                                                                     "strains.csv (reconstructed)")
