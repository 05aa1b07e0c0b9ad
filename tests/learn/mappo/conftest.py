import pytest
import torch


@pytest.fixture(autouse=True)
def one_torch_thread():
    """One torch thread, as training runs (two contend on the shared 2-core machine)."""
    before = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(before)
