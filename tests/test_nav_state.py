"""The nav record: every field reads back by attribute on the Python side as the kernel wrote it."""
import numpy as np

from sitl.control.nav_state import NAV_DTYPE, new_nav


def test_no_nav_field_is_shadowed_by_a_numpy_record_attribute():
    # np.record resolves methods before fields: a field named e.g. "item" would read as a method.
    assert [f for f in NAV_DTYPE.names if hasattr(np.record, f)] == []


def test_nav_fields_write_through_and_read_back():
    nav = new_nav()
    assert nav.contact and nav.stop_on_end and not nav.armed
    for i, name in enumerate(NAV_DTYPE.names):
        setattr(nav, name, i % 2 if NAV_DTYPE[name] == np.bool_ else i)
    assert [getattr(nav, name) for name in NAV_DTYPE.names] == \
        [i % 2 if NAV_DTYPE[name] == np.bool_ else i for i, name in enumerate(NAV_DTYPE.names)]
