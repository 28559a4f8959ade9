"""Small models with known structure, for the tests, the benchmarks and the docstring Examples."""

from __future__ import annotations

import random

import numpy as np
import sympy as sp

from .errors import OptionError
from .model._system import System
from .model._numeric import NumericModel

__all__ = ["random_hopf_system", "brusselator_1d", "brusselator_1d_numeric", "typical_section",
           "circular_oscillator", "paper000_airfoil"]


def random_hopf_system(n: int, seed: int, cubic: bool = True, terms_per_equation: int = 3) -> System:
    """A random exact polynomial system with a Hopf pair ``+-i omega`` at ``mu = 0`` by construction.

    ``x' = T J T^{-1} x + mu x + N(x)`` with ``J = [[0, -omega], [omega, 0]] (+) S``, ``S`` upper
    triangular with negative diagonal (a stable part), ``T`` a random integer matrix, rational
    ``omega``, and random rational quadratic (and cubic) terms.  The equilibrium is the origin,
    the Hopf point is ``mu = 0`` with ``d Re lambda / d mu = 1``.

    Parameters
    ----------
    n : int
        Number of states (at least 2).
    seed : int
        Seed of the generator: the same seed gives the same system.
    cubic : bool, default True
        Add random cubic terms (otherwise quadratic only).
    terms_per_equation : int, default 3
        Nonlinear terms drawn per equation.

    Returns
    -------
    System
        Exact (rational) system in ``x0..x{n-1}`` with the parameter ``mu`` (default 0).

    Raises
    ------
    OptionError
        ``n < 2``.

    Examples
    --------
    >>> import normalform as nf
    >>> from normalform.oracles import random_hopf_system
    >>> s = random_hopf_system(3, seed=1)
    >>> hp = nf.hopf_point(s, "mu", (-0.5, 0.5))
    >>> abs(hp.value) < 1e-12, round(hp.omega, 12)  # mu = 0, omega = 3/4 by construction
    (True, 0.75)
    """
    if n < 2:
        raise OptionError(f"n must be >= 2 (a Hopf point needs two states), got {n}.")
    rnd = random.Random(seed)
    R = sp.Rational
    omega = R(rnd.randint(2, 7), rnd.randint(2, 4))
    J = sp.zeros(n, n)
    J[0, 1], J[1, 0] = -omega, omega
    for i in range(2, n):
        J[i, i] = -R(rnd.randint(1, 9), rnd.randint(1, 3))
        for j in range(i + 1, n):
            J[i, j] = R(rnd.randint(-3, 3), 2)
    while True:
        T = sp.Matrix(n, n, lambda i, j: rnd.randint(-2, 2) + (3 if i == j else 0))
        if T.det() != 0:
            break
    A = T * J * T.inv()
    xs = [sp.Symbol(f"x{i}", real=True) for i in range(n)]
    mu = sp.Symbol("mu", real=True)
    X = sp.Matrix(xs)
    rhs = list(A * X + mu * X)
    for i in range(n):
        for _ in range(terms_per_equation):
            a, b = rnd.randrange(n), rnd.randrange(n)
            rhs[i] += R(rnd.randint(-5, 5), rnd.randint(1, 4)) * xs[a] * xs[b]
            if cubic:
                c = rnd.randrange(n)
                rhs[i] += R(rnd.randint(-5, 5), rnd.randint(1, 4)) * xs[a] * xs[b] * xs[c]
    return System.from_equations([x.name for x in xs], rhs, {"mu": 0}, name=f"random{n}_{seed}",
                                 hopf={"parameter": "mu", "bracket": (-0.5, 0.5)})


def brusselator_1d(N: int, a=2, du=1, dv=sp.Rational(1, 2), length=10):
    """1-D Brusselator with diffusion on N nodes at its uniform Hopf point ``B = 1 + a^2``.

    Neumann boundaries by ghost-node reflection; states ``[u_0..u_{N-1}, v_0..v_{N-1}]``.
    With ``du >= dv`` the non-uniform modes have trace < 0 and det > 0 at ``B_c``, so the
    uniform mode (frequency ``a``) is the only critical one.

    Parameters
    ----------
    N : int
        Number of nodes (``2 N`` states).
    a : number, default 2
        The feed ``A`` (exact numbers stay exact); the Hopf point is ``B = 1 + a^2``.
    du, dv : number, default 1 and 1/2
        Diffusion coefficients of ``u`` and ``v``.
    length : number, default 10
        Length of the domain; ``h = length / (N - 1)``.

    Returns
    -------
    system : System
        The model (parameters ``A, B, Du, Dv, h``; ``B`` at its Hopf value).
    x0 : numpy.ndarray
        The uniform equilibrium ``(a, B / a)`` on every node.
    omega : float
        The Hopf frequency ``a``.

    Examples
    --------
    >>> import normalform as nf
    >>> from normalform.oracles import brusselator_1d
    >>> system, x0, omega = brusselator_1d(4)
    >>> hp = nf.hopf_point(system, "B", (4.5, 5.5), guess=x0)
    >>> round(hp.value, 10), round(hp.omega, 10), omega  # B = 1 + a^2, omega = a
    (5.0, 2.0, 2.0)
    """
    A, B, Du, Dv, h = sp.symbols("A B Du Dv h", real=True)
    u = sp.symbols(f"u0:{N}", real=True)
    v = sp.symbols(f"v0:{N}", real=True)

    def lap(w, i):
        left = w[i - 1] if i > 0 else w[1]
        right = w[i + 1] if i < N - 1 else w[N - 2]
        return (left - 2 * w[i] + right) / h**2

    rhs = [A - (B + 1) * u[i] + u[i] ** 2 * v[i] + Du * lap(u, i) for i in range(N)]
    rhs += [B * u[i] - u[i] ** 2 * v[i] + Dv * lap(v, i) for i in range(N)]
    a = sp.nsimplify(a)
    b = 1 + a**2
    system = System.from_equations([s.name for s in u + v], rhs,
                                   {"A": a, "B": b, "Du": du, "Dv": dv, "h": sp.Rational(length, N - 1)},
                                   name=f"brusselator1d_{N}")
    x0 = np.r_[np.full(N, float(a)), np.full(N, float(b / a))]
    return system, x0, float(a)


def brusselator_1d_numeric(N: int, a: float = 2.0, b: float | None = None, du: float = 1.0, dv: float = 0.5,
                           length: float = 10.0, boundary: str = "neumann"):
    """The 1-D Brusselator on N nodes as a :class:`~normalform.model.NumericModel` (NumPy f, sparse Jacobian).

    ``u_i' = A - (B + 1) u_i + u_i^2 v_i + Du (L u)_i``, ``v_i' = B u_i - u_i^2 v_i + Dv (L v)_i``,
    states ``[u_0..u_{N-1}, v_0..v_{N-1}]``, parameters ``A, B, Du, Dv`` (default ``B``: ``1 + a^2``).
    ``boundary="neumann"``: mirror ghost nodes, ``h = length / (N - 1)`` (as :func:`brusselator_1d`);
    the uniform mode is an exact eigenmode, so the first Hopf point is ``B = 1 + A^2``, ``omega = A``.
    ``boundary="dirichlet"``: ``u = A``, ``v = B / A`` at the two ends (outside the N nodes),
    ``h = length / (N + 1)``; the critical mode is ``sin(pi x / length)`` with
    ``kappa_1 = (4 / h^2) sin^2(pi / (2 (N + 1)))``, so the Hopf point is
    ``B = 1 + A^2 + (Du + Dv) kappa_1`` with ``omega^2 = B A^2 - (A^2 + Dv kappa_1)^2``.
    The equilibrium is ``(A, B / A)`` on every node in both cases.

    Parameters
    ----------
    N : int
        Number of nodes (``2 N`` states).
    a : float, default 2.0
        The feed ``A``.
    b : float, optional
        The parameter ``B`` (default ``1 + a^2``, the Neumann Hopf point).
    du, dv : float, default 1.0 and 0.5
        Diffusion coefficients.
    length : float, default 10.0
        Length of the domain.
    boundary : {"neumann", "dirichlet"}
        Boundary conditions (see above).

    Returns
    -------
    NumericModel
        The model, with a sparse Jacobian filled in place on a fixed pattern.

    Raises
    ------
    OptionError
        An unknown ``boundary``.

    Examples
    --------
    >>> from normalform.oracles import brusselator_1d_numeric
    >>> m = brusselator_1d_numeric(50)
    >>> m.n, m.name
    (100, 'brusselator1d_neumann_50')
    """
    import scipy.sparse as sps


    if boundary not in ("neumann", "dirichlet"):
        raise OptionError(f"boundary must be 'neumann' or 'dirichlet', got {boundary!r}")
    h = length / (N - 1) if boundary == "neumann" else length / (N + 1)
    main = np.full(N, -2.0)
    upper = np.ones(N - 1)
    lower = np.ones(N - 1)
    if boundary == "neumann":
        upper[0] = 2.0
        lower[-1] = 2.0
    L = sps.diags([lower, main, upper], [-1, 0, 1], format="csr") / h**2
    ends = np.zeros(N)
    ends[0] = ends[-1] = 1.0 / h**2  # Dirichlet: the boundary values enter as a constant

    def f(x, p):
        A, B, Du, Dv = p
        u, v = x[:N], x[N:]
        u2v = u * u * v
        fu = A - (B + 1) * u + u2v + Du * (L @ u)
        fv = B * u - u2v + Dv * (L @ v)
        if boundary == "dirichlet":
            e = ends.reshape((N,) + (1,) * (x.ndim - 1))
            fu = fu + Du * A * e
            fv = fv + Dv * (B / A) * e
        return np.concatenate([fu, fv], axis=0)

    # the Jacobian on a fixed sparsity pattern: [[diag(2uv - B - 1) + Du L, diag(u^2)],
    # [diag(B - 2uv), diag(-u^2) + Dv L]], filled in place (no sparse assembly per call)
    eye = sps.identity(N, format="csr")
    pattern = sps.bmat([[eye + L, eye], [eye, eye + L]], format="csc")
    pattern.sort_indices()
    rows = pattern.indices
    cols = np.repeat(np.arange(2 * N), np.diff(pattern.indptr))
    Lfull = sps.bmat([[L, None], [None, L]], format="csc")
    lap = np.asarray(Lfull[rows, cols]).ravel()
    top, left = rows < N, cols < N
    d11 = top & left & (rows == cols)
    d12 = top & ~left & (cols == rows + N)
    d21 = ~top & left & (rows == cols + N)
    d22 = ~top & ~left & (rows == cols)
    r11, r12, r21, r22 = rows[d11], rows[d12], rows[d21] - N, rows[d22] - N

    def jacobian(x, p):
        A, B, Du, Dv = p
        u, v = x[:N], x[N:]
        data = lap * np.where(top, Du, Dv)
        data[d11] += 2 * u[r11] * v[r11] - B - 1
        data[d12] += u[r12] ** 2
        data[d21] += B - 2 * u[r21] * v[r21]
        data[d22] -= u[r22] ** 2
        return sps.csc_matrix((data, pattern.indices, pattern.indptr), shape=pattern.shape)

    b = 1 + a**2 if b is None else b
    return NumericModel(f, jacobian, 2 * N, name=f"brusselator1d_{boundary}_{N}",
                        parameters={"A": a, "B": b, "Du": du, "Dv": dv})


#: defaults of :func:`typical_section` (SI units: kg, N/m, N m/rad, kg/m^3, m/s)
_TYPICAL_SECTION_DEFAULTS = {"k_h": 3529.4, "c_h": 14.6, "k_a": 54.11, "c_a": 0.56, "rho": 1.204,
                             "k_a2": 750.0, "k_a3": 5000.0, "U": 15.0}


def typical_section(**overrides) -> System:
    """A two-dof typical section with quasi-steady aerodynamics: the Examples' stand-in for the rig.

    Heave ``h`` and pitch ``alpha`` (state ``[h, h_dot, alpha, alpha_dot]``, ``ordering="interleaved"``)
    in ``M q'' + D q' + K q + N(q) = 0`` with ``q = 2 pi rho b`` (lift slope ``2 pi`` times the
    semi-chord ``b = 0.15`` m)::

        M = [[17.5, 0.19], [0.19, 0.18]]
        D = [[c_h + q U, 0], [-0.05 q U, c_a]]
        K = [[k_h, q U^2], [0, k_a - 0.05 q U^2]]
        N = [0, k_a2 alpha^2 + k_a3 alpha^3]

    The structural numbers are of the order of the flutter rig's, but this is a stand-in for the
    documentation, not the rig's model (that one, with unsteady aerodynamics, is
    ``models/flutter_rig.py``).  The Hopf point is the flutter speed, ``U_f = 12.39`` m/s, searched
    for in ``(5, 25)`` m/s; the system is named ``"typical_section"``.

    Parameters
    ----------
    **overrides : float
        New defaults for any of ``k_h`` (3529.4 N/m), ``c_h`` (14.6 N s/m), ``k_a`` (54.11 N m/rad),
        ``c_a`` (0.56 N m s/rad), ``rho`` (1.204 kg/m^3), ``k_a2`` (750 N m/rad^2),
        ``k_a3`` (5000 N m/rad^3) and ``U`` (15 m/s), e.g. ``k_a2=0.0`` for a cubic spring only.

    Returns
    -------
    System
        The exact symbolic model (parameters as above, Hopf parameter ``U``).

    Raises
    ------
    OptionError
        If an override names no parameter of the model.

    Examples
    --------
    >>> from normalform.oracles import typical_section
    >>> typical_section()
    System('typical_section', states=['h', 'h_dot', 'alpha', 'alpha_dot'], parameters={'k_h': '3529.4', 'c_h': '14.6', 'k_a': '54.11', 'c_a': '0.56', 'rho': '1.204', 'k_a2': '750', 'k_a3': '5000', 'U': '15'})
    >>> float(typical_section(k_a2=0.0).defaults["k_a2"])  # a cubic pitch spring only
    0.0
    >>> typical_section(k_b=1.0)
    Traceback (most recent call last):
    ...
    normalform.errors.OptionError: typical_section has no parameter k_b; choose among k_h, c_h, k_a, c_a, rho, k_a2, k_a3, U.
    """
    unknown = sorted(set(overrides) - set(_TYPICAL_SECTION_DEFAULTS))
    if unknown:
        raise OptionError(f"typical_section has no parameter {', '.join(unknown)}; "
                          f"choose among {', '.join(_TYPICAL_SECTION_DEFAULTS)}.")
    q = "2*pi*rho*0.15"  # quasi-steady lift slope x semi-chord
    return System.from_mechanical(
        ["h", "alpha"], M=[[17.5, 0.19], [0.19, 0.18]],
        D=[[f"c_h + {q}*U", 0], [f"-0.05*{q}*U", "c_a"]],
        K=[["k_h", f"{q}*U**2"], [0, f"k_a - 0.05*{q}*U**2"]],
        N=[0, "k_a2*alpha**2 + k_a3*alpha**3"], ordering="interleaved",
        parameters={**_TYPICAL_SECTION_DEFAULTS, **overrides},
        hopf={"parameter": "U", "bracket": (5.0, 25.0)}, name="typical_section")


def circular_oscillator(mu="-3/16") -> System:
    """An oscillator whose limit cycles are exact circles (a closed-form oracle for CBC and continuation).

    ``x'' + x = g(r^2) x'`` with ``g = mu + r^2 - r^4`` and ``r^2 = x^2 + x'^2``: every circle
    ``r^2 = s`` with ``g(s) = 0`` is a cycle of frequency 1 rad/s, so the cycles are
    ``r^2 = (1 +- sqrt(1 + 4 mu)) / 2``.  At the default ``mu = -3/16`` there is an unstable cycle of
    amplitude 1/2 and a stable one of amplitude ``sqrt(3)/2 = 0.866``; the equilibrium has
    ``lambda = mu/2 +- i sqrt(1 - mu^2/4)``.  Built with :meth:`System.from_mechanical` as
    ``M = 1, D = 0, K = 1, N = -g x'`` (states ``x, x_dot``), named ``"circles"``.

    Parameters
    ----------
    mu : number or str, default "-3/16"
        Default of the parameter ``mu`` (a string is read exactly, ``"-3/16"`` stays rational).

    Returns
    -------
    System
        The symbolic model, parameter ``mu``.

    Examples
    --------
    >>> from normalform.oracles import circular_oscillator
    >>> osc = circular_oscillator()
    >>> osc
    System('circles', states=['x', 'x_dot'], parameters={'mu': '-3/16'})
    """
    g = "(mu + (x**2 + x_dot**2) - (x**2 + x_dot**2)**2)"
    return System.from_mechanical(["x"], [[1]], [[0]], [[1]], N=[f"-{g}*x_dot"],
                                  parameters={"mu": mu}, name="circles")


def paper000_airfoil():
    """The linear airfoil of paper 000, Section 5, at its critical point: ``A`` (88), ``b`` (95), ``Q`` (97).

    ``A`` is the state matrix (88) of the two-dof airfoil at the double-zero point ``p_c``, in
    the velocity-first state ``[h', alpha', h, alpha]`` of (89), as printed (8 digits, so Jordan
    chains and the modal LQR need ``tol=1e-6, cluster_tol=1e-3``); its eigenvalues are a double,
    non-semi-simple pair ``+-0.67318887j`` (91).  ``b`` is the input of a control moment on the pitch
    (95) and ``Q`` the state weight of the LQR design (97).

    Returns
    -------
    A : ndarray, shape (4, 4)
        State matrix (88).
    b : ndarray, shape (4,)
        Input vector (95).
    Q : ndarray, shape (4, 4)
        State weight (97).

    Examples
    --------
    >>> import numpy as np
    >>> from normalform.oracles import paper000_airfoil
    >>> A, b, Q = paper000_airfoil()
    >>> A.shape, b.shape, Q.shape
    ((4, 4), (4,), (4, 4))
    >>> np.sort(np.linalg.eigvals(A).imag).round(6).tolist()  # the double pair +-0.67318887j (91)
    [-0.673189, -0.673189, 0.673189, 0.673189]
    """
    A = np.array([[0, 0, -0.28571429, -0.19632103], [0, 0, 0.14285714, -0.62065221],
                  [1, 0, 0, 0], [0, 1, 0, 0]])
    b = np.array([-4 / 7, 16 / 7, 0, 0])
    Q = np.array([[0.25, 0, 0, 0], [0, 0.5, 0, 0], [0, 0, 1, 0.25], [0, 0, 0.25, 0.5]])
    return A, b, Q
