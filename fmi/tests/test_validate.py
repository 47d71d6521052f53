"""fmpy validates the model description of every exported FMU (XML schema, variable names, model
structure, start values, causality and variability, units)."""

import zipfile

import pytest
from fmpy import read_model_description
from fmpy.validation import validate_fmu

from conftest import MODELS, fmu_path


@pytest.mark.parametrize("model", MODELS)
@pytest.mark.parametrize("kind", ["both", "cs", "me"])
def test_validate_fmu_finds_no_problem(fmu_dir, model, kind):
    path = fmu_path(fmu_dir, model, kind)
    assert validate_fmu(path) == []
    md = read_model_description(path)
    assert (md.coSimulation is not None) == (kind in ("both", "cs"))
    assert (md.modelExchange is not None) == (kind in ("both", "me"))
    ident = model.replace("-", "_")
    with zipfile.ZipFile(path) as z:
        assert f"binaries/linux64/{ident}.so" in z.namelist()


@pytest.mark.parametrize("model", MODELS)
def test_variables_units_and_defaults_are_declared(fmu_dir, model):
    md = read_model_description(fmu_path(fmu_dir, model))
    by_name = {v.name: v for v in md.modelVariables}
    assert by_name["zr"].causality == "input"
    assert by_name["zr_dot"].causality == "input"
    for q in ("zs", "zu"):
        assert by_name[q].causality == "output" and by_name[q].unit == "m"
        assert by_name[q + "_dot"].derivative is by_name[q]
        assert by_name[q + "_ddot"].derivative is by_name[q + "_dot"]
    ks = by_name["ks"]
    assert (ks.causality, ks.variability, ks.unit) == ("parameter", "tunable", "N/m")
    assert float(ks.start) == 38404.0
    units = {u.name: u for u in md.unitDefinitions}
    assert units["N/m"].baseUnit.kg == 1 and units["N/m"].baseUnit.s == -2
    assert md.coSimulation.canInterpolateInputs
    assert len(md.derivatives) == 4
