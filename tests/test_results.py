"""Results are immutable all the way down, serialise to JSON, and print themselves briefly.

Every public result class is built from a small model whose key numbers are known in closed
form (the Brusselator: Hopf at ``B = 1 + A^2`` with ``omega = A`` and ``dRe(lambda)/dB = 1/2``;
the Stuart-Landau oscillator: Hopf at ``r = 0``, ``omega = 1``, ``l1 = 2 c3r``).  A recursive
walker visits every field (and every cached value) and fails on a writeable array, a dict, a
list or a set; a synthetic result that holds those shows the walker catches them.
"""

import dataclasses
import json
import pathlib
import shutil
import subprocess
from types import MappingProxyType

import numpy as np
import pytest

import normalform as nf
from normalform._frozen import FrozenResult
from normalform.manifold._series import Series
from normalform.reporting import TEX_PREAMBLE

MODELS = pathlib.Path(__file__).resolve().parent.parent / "models"
PDFLATEX = shutil.which("pdflatex")
#: the inputs a result refers to (not part of its data, not frozen by it)
MODEL_TYPES = ("System", "NumericModel", "SeriesRing", "Kernel", "SparseTensor", "MechanicalForm", "HopfSpec")


def offences(obj, path="result", seen=None):
    """Every place below ``obj`` where something mutable is reachable (a list of paths)."""
    seen = set() if seen is None else seen
    if id(obj) in seen or type(obj).__name__ in MODEL_TYPES or isinstance(obj, type) or callable(obj) \
            and not dataclasses.is_dataclass(obj):
        return []
    seen.add(id(obj))
    if isinstance(obj, np.ndarray):
        bad = [f"{path}: writeable array"] if obj.flags.writeable else []
        if obj.dtype == object:
            for i, v in enumerate(obj.flat):
                bad += offences(v, f"{path}.flat[{i}]", seen)
        return bad
    if isinstance(obj, (dict, list, set, bytearray)):
        return [f"{path}: {type(obj).__name__}"]
    if isinstance(obj, MappingProxyType):
        return [b for k, v in obj.items() for b in offences(v, f"{path}[{k!r}]", seen)]
    if isinstance(obj, (tuple, frozenset)):
        return [b for i, v in enumerate(obj) for b in offences(v, f"{path}[{i}]", seen)]
    if isinstance(obj, Series):
        return offences(obj.terms, f"{path}.terms", seen)
    if dataclasses.is_dataclass(obj):
        bad = [] if obj.__dataclass_params__.frozen else [f"{path}: a mutable dataclass"]
        names = [f.name for f in dataclasses.fields(obj)] + [k for k in vars(obj) if k not in
                                                             {f.name for f in dataclasses.fields(obj)}]
        return bad + [b for n in names for b in offences(getattr(obj, n), f"{path}.{n}", seen)]
    return []


def check_frozen(result):
    """The walker finds nothing, and every way of writing into the result raises."""
    assert offences(result) == []
    f0 = dataclasses.fields(result)[0]
    with pytest.raises(dataclasses.FrozenInstanceError):
        setattr(result, f0.name, None)
    for f in dataclasses.fields(result):
        v = getattr(result, f.name)
        if isinstance(v, np.ndarray) and v.size:
            with pytest.raises(ValueError):
                v.flat[0] = v.flat[0]
        if isinstance(v, MappingProxyType):
            with pytest.raises(TypeError):
                v["x"] = 1


def check_shows(result, *numbers, digits=6):
    """to_dict goes through JSON; repr is short; repr and the displays show ``numbers``."""
    doc = json.loads(json.dumps(result.to_dict()))
    text = repr(result)
    assert len(text) < 600 and len(text.splitlines()) <= 8, text
    assert "array(" not in text, text
    md, tex = result._repr_markdown_(), result._repr_latex_()
    for x in numbers:
        s = f"{x:.{digits}g}"
        assert s in text, (s, text)
        assert s in md, (s, md)
        assert s in tex, (s, tex)
    return doc


def compile_latex(body: str, tmp_path):
    if PDFLATEX is None:
        pytest.skip("pdflatex is not installed (.ci/run installs texlive-latex-base)")
    tex = "\n".join([*TEX_PREAMBLE, r"\begin{document}", body, r"\end{document}"])
    (tmp_path / "r.tex").write_text(tex)
    out = subprocess.run([PDFLATEX, "-halt-on-error", "-interaction=nonstopmode", "r.tex"], cwd=tmp_path,
                         capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stdout[-2000:]


# ---------------------------------------------------------------------- fixtures
@pytest.fixture(scope="module")
def brusselator():
    return nf.load_model(MODELS / "brusselator.toml")


@pytest.fixture(scope="module")
def landau():
    return nf.load_model(MODELS / "stuart_landau.toml")


@pytest.fixture(scope="module")
def hopf(brusselator):
    return nf.hopf_point(brusselator)


@pytest.fixture(scope="module")
def landau_hopf(landau):
    return nf.hopf_point(landau)


#: Brusselator with A = 3/2: Hopf at B = 1 + A^2 = 3.25, omega = A = 1.5, dRe(lambda)/dB = 1/2
#: (trace B - 1 - A^2 over 2); the equilibrium is (A, B/A)
A = 1.5
B_C, OMEGA_B, TRANS_B = 1 + A ** 2, A, 0.5
#: Stuart-Landau with c3r = -3/4, c5r = -1/5: Hopf at r = 0, omega = 1, l1 = 2 c3r, l2 = 4 c5r
C3R, C5R = -0.75, -0.2
L1, L2 = 2 * C3R, 4 * C5R


@pytest.fixture(scope="module")
def bruss():
    return nf.load_model(MODELS / "brusselator.toml").with_defaults(A="3/2", B="13/4")


@pytest.fixture(scope="module")
def sl():
    return nf.load_model(MODELS / "stuart_landau.toml").with_defaults(c3r="-3/4", c5r="-1/5")


@pytest.fixture(scope="module")
def hp(bruss):
    return nf.hopf_point(bruss, "B", (2.5, 4.0))


@pytest.fixture(scope="module")
def sl_nf(sl):
    return nf.normal_form(sl, 5, exact=False)


# ---------------------------------------------------------------------- the walker itself
@dataclasses.dataclass(frozen=True)
class _Leaky:  # a frozen dataclass that does not freeze what it holds
    array: np.ndarray
    table: dict
    items: list
    nested: tuple


def test_the_walker_flags_a_writeable_array_a_dict_and_a_list():
    leaky = _Leaky(np.zeros(3), {"a": 1}, [1, 2], (MappingProxyType({"deep": np.ones(2)}),))
    found = offences(leaky)
    assert any("array" in f and ".array" in f for f in found)
    assert any(".table: dict" in f for f in found) and any(".items: list" in f for f in found)
    assert any("nested[0]['deep']: writeable array" in f for f in found)


def test_the_helper_freezes_nested_values_and_keeps_the_callers_array_writeable():
    from normalform._frozen import freeze
    a = np.arange(3.0)
    frozen = freeze({"a": a, "b": [1, {"c": a}], "s": {1, 2}})
    assert a.flags.writeable and not frozen["a"].flags.writeable and frozen["a"] is not a
    assert offences(frozen) == [] and isinstance(frozen["b"], tuple) and isinstance(frozen["s"], frozenset)
    with pytest.raises(TypeError):
        frozen["b"][1]["c"] = 0


def test_every_public_result_class_freezes_itself():
    """Each result class of the subpackages' namespaces is a frozen dataclass built on the mixin."""
    import importlib
    inputs = {"System", "HopfSpec", "MechanicalForm", "Kernel", "SparseTensor", "NumericModel", "SeriesRing",
              "FeedbackLaw", "GreyBoxParametrisation", "Term", "IdentifiedModel", "Axis", "Quantity",
              "SampleSet"}
    missing = []
    for sub in "model equilibria manifold forms continuation cbc identify control sweep".split():
        mod = importlib.import_module(f"normalform.{sub}")
        for name in mod.__all__:
            obj = getattr(mod, name)
            if isinstance(obj, type) and dataclasses.is_dataclass(obj) and name not in inputs \
                    and not name.endswith("Settings"):
                if not (obj.__dataclass_params__.frozen and issubclass(obj, FrozenResult)):
                    missing.append(f"{sub}.{name}")
    assert issubclass(nf.Report, FrozenResult)
    assert missing == []


# ---------------------------------------------------------------------- each result
def test_hopf_point(hp, tmp_path):
    check_frozen(hp)
    assert offences(hp.q) == [] and offences(hp.p) == []
    doc = check_shows(hp, B_C, OMEGA_B, TRANS_B)
    assert abs(doc["value"] - B_C) < 1e-9 and abs(doc["omega"] - OMEGA_B) < 1e-9
    assert abs(doc["transversality"] - TRANS_B) < 1e-9
    assert np.allclose(list(doc["equilibrium"].values()), [A, B_C / A], atol=1e-9)
    assert "n = 2" in repr(hp) and "dRe(lambda)/dB" in repr(hp)
    compile_latex(hp._repr_latex_(), tmp_path)


def test_equilibrium_branch_and_its_special_points(bruss, tmp_path):
    br = nf.continue_equilibria(bruss, "B", (2.5, 4.0))
    check_frozen(br)
    doc = check_shows(br)
    hopfs = [s for s in br.special_points if s.type == "H"]
    assert len(hopfs) == 1 and abs(hopfs[0].value - B_C) < 1e-6 and abs(hopfs[0].omega - OMEGA_B) < 1e-6
    check_frozen(hopfs[0])
    sd = json.loads(json.dumps(hopfs[0].to_dict()))
    assert abs(sd["value"] - B_C) < 1e-6
    assert f"{B_C:.6g}" in br._repr_markdown_() and f"{B_C:.6g}" in br._repr_latex_()
    assert len(repr(br)) < 600 and json.dumps(doc)
    compile_latex(br._repr_latex_() + hopfs[0]._repr_latex_(), tmp_path)


def test_center_manifold_normal_form_and_lco(sl, sl_nf, tmp_path):
    cm = sl_nf.manifold
    check_frozen(cm)
    with pytest.raises(TypeError):
        cm.H[0].terms[next(iter(cm.H[0].terms))] = 0  # the series of H are read-only too
    doc = check_shows(cm, 0.0, 1.0)
    assert doc["order"] == 5 and doc["residual"] == 0 or abs(doc["residual"]) < 1e-12
    check_frozen(sl_nf)
    d = check_shows(sl_nf, L1, L2)
    assert abs(d["lyapunov"]["l1"]["value"] - L1) < 1e-12 and abs(d["lyapunov"]["l2"]["value"] - L2) < 1e-12
    assert "order 5" in repr(sl_nf) and "supercritical" in repr(sl_nf)
    compile_latex(sl_nf._repr_latex_() + cm._repr_latex_(), tmp_path)
    lco = sl_nf.lco()
    check_frozen(lco)
    json.dumps(lco.to_dict())
    assert len(repr(lco)) < 600
    crit = sl_nf.criticality_info
    check_frozen(crit)
    check_frozen(sl_nf.lyapunov_entry(1))
    assert abs(json.loads(json.dumps(sl_nf.lyapunov_entry(1).to_dict()))["value"] - L1) < 1e-12


def test_simplest_normal_form(sl, tmp_path):
    snf = nf.simplest_normal_form(sl, 3, exact=False)
    check_frozen(snf)
    doc = json.loads(json.dumps(snf.to_dict()))
    assert doc
    text = repr(snf)
    assert len(text) < 600 and "array(" not in text
    assert snf._repr_markdown_() and snf._repr_latex_()
    compile_latex(snf._repr_latex_(), tmp_path)


def test_invariant_and_numeric_coefficients(sl, tmp_path):
    h = nf.hopf_point(sl)
    inv = nf.invariant_coefficients(sl, h)
    check_frozen(inv)
    doc = check_shows(inv, L1, L2)
    assert abs(doc["l1"] - L1) < 1e-12 and abs(doc["c1"][0] - L1) < 1e-12  # omega = 1: c1 = l1 omega
    num = nf.numeric_lyapunov(nf.model.NumericModel.from_system(sl), h)
    check_frozen(num)
    doc = check_shows(num, L1, digits=4)
    assert abs(doc["l1"] - L1) < 1e-6
    compile_latex(inv._repr_latex_() + num._repr_latex_(), tmp_path)


def test_periodic_orbit_branch(sl, tmp_path):
    br = nf.continue_from_hopf(sl, to=0.2)
    check_frozen(br)
    doc = check_shows(br)
    # the orbits of z' = (r + i) z + c3 z|z|^2 + c5 z|z|^4: r + c3r rho^2 + c5r rho^4 = 0
    r_end = float(br.values.max())
    assert abs(r_end - 0.2) < 1e-6 and f"{r_end:.6g}" in repr(br) and f"{len(br)} points" in repr(br)
    assert doc["parameter"] == "r" and doc["status"] == br.status
    compile_latex(br._repr_latex_(), tmp_path)
    for obj in (*br.special_points, *[o for o in getattr(br, "orbits", ())][-1:]):
        check_frozen(obj)
        json.dumps(obj.to_dict())


def test_report(sl, tmp_path):
    rep = nf.build_report(sl)
    check_frozen(rep)
    doc = json.loads(rep.to_json())
    assert abs(doc["lyapunov"]["l1"]["value"] - L1) < 1e-12 and doc == json.loads(json.dumps(rep.to_dict()))
    text = repr(rep)
    assert len(text) < 600 and f"{L1:.6g}" in text and "supercritical" in text
    assert f"{L1:.6g}" in rep._repr_markdown_() and "\\begin{document}" in rep._repr_latex_()
    d = rep.to_dict()
    d["lyapunov"]["l1"]["value"] = 0.0  # a plain copy: the report is untouched
    assert rep.document["lyapunov"]["l1"]["value"] == L1


def test_pickling_keeps_results_frozen(sl_nf):
    import pickle
    crit = sl_nf.criticality_info
    again = pickle.loads(pickle.dumps(crit))
    assert again == crit and offences(again) == []


def test_forced_hopf_results():
    from normalform.cbc import ForcedHopf
    fh = ForcedHopf(a1=-0.1, b1=1.0, a2=-1.0, b2=0.0)
    check_frozen(fh)
    sols = fh.phase_locked(w=0.5, eps=0.05)
    fam = fh.family(0.05, np.linspace(0.0, 2.0, 41))
    for result in (*sols, fam):
        check_frozen(result)
        json.dumps(result.to_dict())
        assert len(repr(result)) < 600 and "array(" not in repr(result)
    for p in sols:  # the amplitude solves the locking condition P(R, w, eps) = 0 (checked against P itself)
        assert abs(fh.P(json.loads(json.dumps(p.to_dict()))["R"], 0.5, 0.05)) < 1e-10


def test_jordan_chain_results():
    from normalform.control import jordan_chains
    J = np.array([[0.0, -1, 1, 0], [1, 0, 0, 1], [0, 0, 0, -1], [0, 0, 1, 0]])  # +-i, each a 2x2 Jordan block
    basis = jordan_chains(J)
    check_frozen(basis)
    doc = json.loads(json.dumps(basis.to_dict()))
    assert doc and len(repr(basis)) < 600
    lam = [complex(b.eigenvalue) for b in basis.blocks]
    assert min(abs(z - 1j) for z in lam) < 1e-6
    for block in basis.blocks:
        check_frozen(block)
