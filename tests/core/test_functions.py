"""The elementary nonlinearities sgn, sat, switch, sig (nftsmc_core.functions)."""
import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from nftsmc_core.functions import sat, sgn, sig, switch

# Bounded so |a|^r stays far from overflow for every exponent drawn below.
reals = st.floats(min_value=-1e6, max_value=1e6, allow_nan=False, allow_infinity=False)
exponents = st.floats(min_value=0.05, max_value=3.0)
layers = st.floats(min_value=1e-6, max_value=1e3)
PROPERTY = settings(max_examples=200, deadline=None)


# --- sgn ---------------------------------------------------------------------

@pytest.mark.parametrize('a, expected', [(-3.5, -1.0), (-1e-300, -1.0), (0.0, 0.0), (-0.0, 0.0),
                                         (1e-300, 1.0), (42.0, 1.0)])
def test_sgn_is_minus_one_zero_or_one_with_sgn_of_zero_equal_to_zero(a, expected):
    assert sgn(a) == expected


# --- sig ---------------------------------------------------------------------

@pytest.mark.parametrize('a, r, expected', [
    (-8.0, 1.0 / 3.0, -2.0),          # the real odd cube root, not a complex power
    (8.0, 1.0 / 3.0, 2.0),
    (-32.0, 3.0 / 5.0, -8.0),         # (-32)^(3/5) read as sig: -(32^(1/5))^3
    (4.0, 0.5, 2.0),
    (-4.0, 0.5, -2.0),
    (0.0, 0.6, 0.0),
    (-2.5, 1.0, -2.5),                # r = 1 is the identity
])
def test_sig_is_the_real_signed_power(a, r, expected):
    np.testing.assert_allclose(sig(a, r), expected, rtol=1e-12, atol=0)


@PROPERTY
@given(a=reals, r=exponents)
def test_sig_has_magnitude_abs_a_to_the_r_and_the_sign_of_a(a, r):
    value = sig(a, r)
    np.testing.assert_allclose(abs(value), abs(a) ** r, rtol=1e-12)
    # |a|^r may underflow to 0 for tiny a; otherwise the sign is that of a
    assert value == 0.0 or np.sign(value) == np.sign(a)


# --- sat -----------------------------------------------------------------------

@PROPERTY
@given(a=reals, phi=layers)
def test_sat_is_a_over_phi_inside_the_layer_and_sgn_outside(a, phi):
    value = sat(a, phi)
    assert -1.0 <= value <= 1.0
    if abs(a) <= phi:
        np.testing.assert_allclose(value, a / phi, rtol=1e-12, atol=1e-300)
    else:
        assert value == np.sign(a)


# --- switch (Eq. 32 selector) ------------------------------------------------------

@PROPERTY
@given(a=reals)
def test_switch_with_zero_layer_is_sgn(a):
    assert switch(a, 0.0) == sgn(a)


@PROPERTY
@given(a=reals, phi=layers)
def test_switch_with_positive_layer_is_sat(a, phi):
    assert switch(a, phi) == sat(a, phi)


@PROPERTY
@given(a=reals, b=reals, phi=st.one_of(st.just(0.0), layers))
def test_switch_is_odd_and_monotone(a, b, phi):
    assert switch(-a, phi) == -switch(a, phi)
    lo, hi = min(a, b), max(a, b)
    assert switch(lo, phi) <= switch(hi, phi)


# --- shared properties ----------------------------------------------------------------

@pytest.mark.parametrize('function, second', [(sig, exponents), (sat, layers)],
                         ids=['sig', 'sat'])
@PROPERTY
@given(data=st.data(), a=reals, b=reals)
def test_sig_and_sat_are_odd_and_monotone_non_decreasing(function, second, data, a, b):
    r = data.draw(second)
    assert function(-a, r) == -function(a, r)
    lo, hi = min(a, b), max(a, b)
    assert function(lo, r) <= function(hi, r)


# --- vectorisation -------------------------------------------------------------------

@pytest.mark.parametrize('function, extra', [(sgn, ()), (sig, (0.6,)), (sat, (0.25,)),
                                             (switch, (0.0,)), (switch, (0.25,))])
def test_functions_act_elementwise_on_arrays_like_on_scalars(function, extra):
    a = np.array([-3.0, -0.1, 0.0, 0.05, 0.7, 12.0])
    batch = function(a, *extra)
    assert np.shape(batch) == a.shape
    np.testing.assert_array_equal(batch, [function(v, *extra) for v in a])
