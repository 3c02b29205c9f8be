import pytest

from alpc.simulation import simulate


@pytest.fixture(scope="session")
def paper_run():
    """The default scenario: set `paper`, 30 s (10 reversals), rtol 1e-6."""
    return simulate("paper", duration=30.0)


@pytest.fixture(scope="session")
def experiment_run():
    """The test-station set (relief and accumulator on), 20 s."""
    return simulate("paper-experiment", duration=20.0)
