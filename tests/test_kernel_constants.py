"""Constants the compiled kernels keep in their own modules must agree.

numba's cache keys a kernel by its own source file only, so the finite
bearing's table kernel restates constants of the direct solve and of the short
bearing instead of importing them (an imported constant, changed, would leave a
stale compiled kernel). These tests catch one copy changed without the other.
"""

from cosim.physics import bearing, finite_bearing, finite_bearing_table


def test_table_and_direct_solve_average_degenerate_tangents_over_the_same_directions():
    # a different count makes the table's tangents at a centred journal differ
    # from the direct solve it was built from
    assert finite_bearing_table._DEGENERATE_DIRECTIONS == finite_bearing._DEGENERATE_DIRECTIONS


def test_table_kernel_success_code_is_the_one_the_structure_checks():
    # structure.py and dynamics.py test the finite kernels' status against
    # bearing._FILM_OK; a different success code would turn every evaluation into
    # a failure (or, with the failure codes, hide one)
    assert finite_bearing_table._OK == bearing._FILM_OK
