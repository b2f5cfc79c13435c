from console.control.roles import Roles


def test_first_client_controls_and_others_observe():
    roles = Roles()
    assert roles.connect(1) is True
    assert roles.connect(2) is False
    assert roles.is_controller(1) and not roles.is_controller(2)
    assert roles.is_controller(None), "the local process (watchdogs, CLI) may always act"


def test_handover_needs_the_controller_and_disconnect_promotes_the_next():
    roles = Roles()
    for c in (1, 2, 3):
        roles.connect(c)
    roles.request(3)
    assert roles.grant(2, 3) is False, "an observer cannot hand out control"
    assert roles.grant(1, 3) is True and roles.controller == 3
    assert roles.pending_requests() == []
    assert roles.disconnect(3) == 1
    assert roles.disconnect(2) is None
    assert roles.controller == 1
