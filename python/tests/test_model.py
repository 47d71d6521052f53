"""Models from Python: names, parameters, evaluation at many states, simulation, sweep, errors."""

import numpy as np
import pytest

import mechgen


def test_models_and_parameters_are_the_registry_s():
    names = mechgen.models()
    assert names[0] == "mcpherson-exact" and "quarter-car-linear" in names
    m = mechgen.Model("quarter-car-linear")
    params = {p["name"]: p for p in m.parameters}
    assert list(params) == ["ms", "mu", "ks", "cs", "kt", "ct"]
    assert params["ks"]["unit"] == "N/m" and params["ks"]["default"] == 38404.0
    assert params["ms"]["min"] == 0.0
    assert m.state_columns == ["zs", "zu", "zs_dot", "zu_dot", "zr", "zr_dot"]
    m.set(ks=30000, cs=2500.0)
    assert m.get("ks") == 30000.0 and m.parameters[2]["value"] == 30000.0
    assert repr(m) == 'Model("quarter-car-linear"; ks=30000.0, cs=2500.0)'


def test_errors_are_python_exceptions_with_the_command_s_line():
    with pytest.raises(mechgen.MechgenError, match=r"unknown model `mcpherson` \(known models: mcpherson-exact"):
        mechgen.Model("mcpherson")
    m = mechgen.Model("quarter-car-linear")
    with pytest.raises(
        mechgen.MechgenError,
        match=r"model `quarter-car-linear` has no parameter `kk` \(parameters: ms, mu, ks, cs, kt, ct\)",
    ):
        m.set(kk=1.0)
    with pytest.raises(ValueError, match="parameter `ms`"):
        m.set(ms=-1.0)
    assert m.get("ms") == 439.4  # a refused set changes nothing
    with pytest.raises(mechgen.MechgenError, match="got 5 columns"):
        m.accelerations(np.zeros((4, 5)))
    with pytest.raises(mechgen.MechgenError, match="road `sine:amp=x`"):
        m.simulate("sine:amp=x", dt=1e-3, t_end=1.0)


def test_accelerations_of_the_linear_quarter_car_are_its_equations_of_motion():
    ms, mu, ks, cs, kt, ct = 400.0, 40.0, 30000.0, 2000.0, 200000.0, 100.0
    m = mechgen.Model("quarter-car-linear").set(ms=ms, mu=mu, ks=ks, cs=cs, kt=kt, ct=ct)
    rng = np.random.default_rng(1)
    x = rng.normal(scale=0.01, size=(1003, 6))
    zs, zu, vs, vu, zr, vr = x.T
    suspension = ks * (zs - zu) + cs * (vs - vu)
    tyre = kt * (zu - zr) + ct * (vu - vr)
    expected = np.column_stack([-suspension / ms, (suspension - tyre) / mu])
    np.testing.assert_allclose(m.accelerations(x), expected, rtol=1e-12, atol=1e-12)
    out = m.outputs(x)
    np.testing.assert_allclose(out[:, 0], zs - zu, rtol=0, atol=0)
    np.testing.assert_allclose(out[:, 2], kt * (zr - zu) + ct * (vr - vu), rtol=1e-13)
    # A strided view is read as the same states.
    np.testing.assert_array_equal(m.accelerations(np.asfortranarray(x)), m.accelerations(x))


def test_the_compiled_lanes_agree_with_the_interpreter_of_the_declaration(mech_file):
    compiled = mechgen.Model("mcpherson-exact")
    interpreted = mechgen.Model.from_mech(mech_file)
    assert interpreted.interpreted and interpreted.state_columns == compiled.state_columns
    assert [p["name"] for p in interpreted.parameters] == [p["name"] for p in compiled.parameters]
    rng = np.random.default_rng(7)
    n = len(compiled.state_columns)
    x = rng.uniform(-0.03, 0.03, size=(501, n))
    a = compiled.accelerations(x)
    # On one thread, row by row in lanes, on all cores: the same bits.
    np.testing.assert_array_equal(a, compiled.accelerations(x, threads=1))
    np.testing.assert_allclose(interpreted.accelerations(x), a, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(interpreted.outputs(x), compiled.outputs(x), rtol=1e-9, atol=1e-12)
    compiled.set(ks=30000.0)
    interpreted.set(ks=30000.0)
    np.testing.assert_allclose(interpreted.accelerations(x), compiled.accelerations(x), rtol=1e-9, atol=1e-9)
    with pytest.raises(mechgen.MechgenError, match="does not simulate|needs a compiled model"):
        interpreted.simulate("paper")


def test_a_simulation_settles_on_the_raised_road_and_a_sweep_spans_the_travel():
    m = mechgen.Model("quarter-car-linear")
    run = m.simulate("paper", dt=1e-3, t_end=30.0, output_interval=0.01)
    t, zs, zu = run["t"], run["zs"], run["zu"]
    assert t[0] == 0.0 and abs(t[-1] - 30.0) < 1e-12 and len(t) == 3001
    # The paper's road rises 50 mm at 15 s; 15 s later the car rests 50 mm up.
    assert abs(zs[-1] - 0.05) < 1e-5 and abs(zu[-1] - 0.05) < 1e-5 and abs(zs[1400]) < 1e-12
    s = mechgen.Model("mcpherson-exact").sweep((-0.05, 0.05), 11)
    np.testing.assert_allclose(s["zu"], np.linspace(-0.05, 0.05, 11), atol=1e-15)
    assert "beta" in s and len(s["beta"]) == 11
