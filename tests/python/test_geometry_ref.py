"""Geometry stage (polar decomposition, rotation log/exp) against scipy, through the public
stage API of sac.h on the "cpu" backend.

Mapping used throughout: libsac's (a1, a2, a3) are the entries A[0][1], A[0][2], A[1][2] of the
skew matrix A = log U (paper eq 7). scipy's rotation vector w (Rotation.as_rotvec) has
U = expm([w]x), [w]x = [[0, -wz, wy], [wz, 0, -wx], [-wy, wx, 0]], so A = [w]x and
    (a1, a2, a3) = (-wz, wy, -wx).
"""
import numpy as np
import pytest
import scipy.linalg
from scipy.spatial.transform import Rotation

from sac._native import ffi, lib

TOL = 1e-10
DOUBLE = 0  # SAC_PRECISION_DOUBLE


@pytest.fixture(scope="module")
def ctx():
    opts = ffi.new("sac_context_options *")
    lib.sac_context_options_init_sized(opts, ffi.sizeof("sac_context_options"))
    backend = ffi.new("char[]", b"cpu")
    opts.backend = backend
    ctxp = ffi.new("sac_context **")
    err = lib.sac_context_create(opts, ctxp)
    assert err == 0, err
    yield ctxp[0]
    lib.sac_context_destroy(ctxp[0])


def _dbl(arr):
    return ffi.from_buffer("double[]", arr, require_writable=True)


def polar(ctx, J):
    J = np.ascontiguousarray(J, dtype=np.float64).reshape(-1, 3, 3)
    U = np.empty_like(J)
    P = np.empty_like(J)
    err = lib.sac_polar_decompose(ctx, DOUBLE, len(J), _dbl(J.copy()), _dbl(U), _dbl(P))
    assert err == 0, err
    return U, P


def rot_log(ctx, U):
    U = np.ascontiguousarray(U, dtype=np.float64).reshape(-1, 3, 3)
    a = np.empty((len(U), 3))
    err = lib.sac_rotation_log(ctx, DOUBLE, len(U), _dbl(U.copy()), _dbl(a))
    assert err == 0, err
    return a


def rot_exp(ctx, a):
    a = np.ascontiguousarray(a, dtype=np.float64).reshape(-1, 3)
    U = np.empty((len(a), 3, 3))
    err = lib.sac_rotation_exp(ctx, DOUBLE, len(a), _dbl(a.copy()), _dbl(U))
    assert err == 0, err
    return U


def a_from_rotvec(w):
    return np.stack([-w[:, 2], w[:, 1], -w[:, 0]], axis=1)


def skew_from_a(a):
    A = np.zeros((3, 3))
    A[0, 1], A[0, 2], A[1, 2] = a
    return A - A.T


def random_J(rng, n):
    J = rng.standard_normal((n, 3, 3))
    J[: n // 3] = np.eye(3) + 0.05 * J[: n // 3]  # frame-to-frame gradients are near I
    return J


def test_polar_matches_scipy_for_positive_det(ctx):
    rng = np.random.default_rng(1)
    J = random_J(rng, 3000)
    J = J[np.linalg.det(J) > 1e-3]
    U, P = polar(ctx, J)
    for j in range(len(J)):
        Us, Ps = scipy.linalg.polar(J[j], side="right")  # J = Us Ps, Ps PSD
        scale = np.linalg.norm(J[j])
        assert np.abs(U[j] - Us).max() <= TOL * max(1.0, np.linalg.cond(J[j]))
        assert np.abs(P[j] - Ps).max() <= TOL * scale * max(1.0, np.linalg.cond(J[j]))


def test_polar_negative_det_keeps_a_rotation(ctx):
    """scipy's U is then a reflection; ours is the rotation nearest to J, and P carries the
    reflection on its smallest eigenvalue: eig(P) = eig(scipy P) with the smallest negated."""
    rng = np.random.default_rng(2)
    J = random_J(rng, 3000)
    J = J[np.linalg.det(J) < -1e-3]
    assert len(J) > 500
    U, P = polar(ctx, J)
    I = np.eye(3)
    for j in range(len(J)):
        scale = np.linalg.norm(J[j])
        assert np.abs(U[j].T @ U[j] - I).max() <= TOL
        assert abs(np.linalg.det(U[j]) - 1.0) <= TOL
        assert np.array_equal(P[j], P[j].T)
        assert np.abs(U[j] @ P[j] - J[j]).max() <= TOL * scale
        _, Ps = scipy.linalg.polar(J[j], side="right")
        want = np.sort(np.linalg.eigvalsh(Ps))
        want[0] = -want[0]
        got = np.sort(np.linalg.eigvalsh(P[j]))
        assert np.abs(np.sort(want) - got).max() <= TOL * scale * np.linalg.cond(J[j])
        # nearest rotation: Kabsch / orthogonal Procrustes with the det correction
        W, s, Vt = np.linalg.svd(J[j])
        D = np.diag([1.0, 1.0, np.sign(np.linalg.det(W @ Vt))])
        R = W @ D @ Vt
        gap = s[1] - s[2]  # conditioning of the nearest rotation when det < 0
        assert np.abs(U[j] - R).max() <= TOL * max(1.0, s[0] / gap)


def test_polar_special(ctx):
    I = np.eye(3)
    cases = [I, np.diag([2.0, 2.0, 1.0]), np.diag([1.0, 1.0, -1.0]), -I,
             np.diag([1.0, 0.5, 0.0]), np.outer([1.0, 2.0, 3.0], [1.0, -1.0, 0.5])]
    U, P = polar(ctx, np.array(cases))
    for j, J in enumerate(cases):
        assert np.abs(U[j].T @ U[j] - I).max() <= TOL
        assert abs(np.linalg.det(U[j]) - 1.0) <= TOL
        assert np.abs(U[j] @ P[j] - J).max() <= TOL * max(1.0, np.linalg.norm(J))
    assert np.array_equal(U[0], I) and np.array_equal(P[0], I)


def test_rotation_log_matches_scipy_rotvec(ctx):
    rng = np.random.default_rng(3)
    R = Rotation.random(5000, random_state=4)
    w = R.as_rotvec()
    keep = np.linalg.norm(w, axis=1) < np.pi - 1e-3  # the sign at pi is a convention
    small = Rotation.from_rotvec(rng.standard_normal((200, 3)) * 1e-7)
    Us = np.concatenate([R.as_matrix()[keep], small.as_matrix()])
    ws = np.concatenate([w[keep], small.as_rotvec()])
    a = rot_log(ctx, Us)
    assert np.abs(a - a_from_rotvec(ws)).max() <= TOL


def test_rotation_exp_matches_scipy(ctx):
    rng = np.random.default_rng(5)
    a = rng.standard_normal((2000, 3)) * rng.uniform(0, 3 * np.pi, (2000, 1)) / np.sqrt(3)
    a[:100] *= 1e-9
    U = rot_exp(ctx, a)
    w = np.stack([-a[:, 2], a[:, 1], -a[:, 0]], axis=1)
    assert np.abs(U - Rotation.from_rotvec(w).as_matrix()).max() <= TOL
    for j in range(0, 2000, 37):  # exp(A) with A from the eq 7 basis, as a matrix exponential
        assert np.abs(U[j] - scipy.linalg.expm(skew_from_a(a[j]))).max() <= TOL


def test_rotation_near_pi_round_trip(ctx):
    rng = np.random.default_rng(6)
    axes = rng.standard_normal((1000, 3))
    axes /= np.linalg.norm(axes, axis=1, keepdims=True)
    angles = np.pi - np.concatenate([np.zeros(250), 10.0 ** rng.uniform(-15, -2, 750)])
    U = Rotation.from_rotvec(axes * angles[:, None]).as_matrix()
    a = rot_log(ctx, U)
    assert np.all(np.linalg.norm(a, axis=1) <= np.pi + TOL)
    assert np.abs(rot_exp(ctx, a) - U).max() <= TOL
    # exactly pi about x: (a1, a2, a3) = (0, 0, +pi) by the sign rule (largest |a_i| positive)
    a = rot_log(ctx, np.diag([1.0, -1.0, -1.0]))
    assert np.abs(a[0] - [0.0, 0.0, np.pi]).max() <= TOL
