"""The ROS domains of concurrent test sessions never meet: scripts/test.sh runs the
real-process session beside the deterministic one's xdist workers."""
import pytest

from integration.harness import domain_band


@pytest.mark.parametrize('count', [1, 2, 3, 8])
def test_a_solo_session_and_every_xdist_worker_draw_from_disjoint_bands(count):
    bands = [set(domain_band())] + [set(domain_band(f'gw{i}', count)) for i in range(count)]
    assert all(bands) and all(1 <= d <= 200 for band in bands for d in band)
    assert sum(map(len, bands)) == len(set().union(*bands))
