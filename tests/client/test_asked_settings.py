"""The desktop viewer's settings as its keys see them: the server's echo with what the keys asked
for over it, until an echo carries it or it is too old (frameless_client/asked_settings.py)."""
from frameless_client.asked_settings import AskedSettings
from frameless_client.viewer import key_action


class Clock:
    def __init__(self):
        self.t = 100.0

    def __call__(self):
        return self.t


HELLO = {"scenes": ["iso"], "scene": {"name": "iso", "volumes": [{"min": 0, "max": 100, "isovalue": 50}]}}
ECHO = {"type": "settings", "alpha": 1.0, "jitter": False, "shadows": True, "reproject": True,
        "isovalues": [50], "encoding": "zstd"}


def press(asked, key):
    action = key_action(key, False, asked.now(), "zstd", True, HELLO)
    assert action is not None and action[0] == "settings", f"{key}: {action}"
    asked.ask(action[1])
    return action[1]


def test_01_nothing_before_the_first_echo_and_the_echo_after_it():
    asked = AskedSettings(clock=Clock())
    assert asked.now() is None
    assert key_action("=", False, asked.now(), "zstd", True, HELLO) is None
    asked.echoed(ECHO)
    assert asked.now() == ECHO
    assert asked.take() == {}


def test_02_presses_within_one_round_trip_each_take_a_step():
    asked = AskedSettings(clock=Clock())
    asked.echoed(ECHO)
    assert press(asked, "=") == {"isovalues": [52]}
    assert press(asked, "=") == {"isovalues": [54]}, "the second press steps from the first, not the echo"
    assert press(asked, "j") == {"jitter": True}
    assert press(asked, "j") == {"jitter": False}, "two toggles cancel"
    assert press(asked, "]") == {"alpha": 1.0}
    assert press(asked, "[") == {"alpha": 0.75}
    assert press(asked, "[") == {"alpha": 0.5}
    assert asked.take() == {"isovalues": [54], "jitter": False, "alpha": 0.5}, "merged, the newest of each"
    assert asked.take() == {}, "each once"


def test_03_an_older_echo_does_not_undo_a_newer_ask_and_the_matching_echo_ends_it():
    asked = AskedSettings(clock=Clock())
    asked.echoed(ECHO)
    press(asked, "=")
    press(asked, "=")
    asked.echoed({**ECHO, "isovalues": [52]})  # the first press's echo
    assert asked.now()["isovalues"] == [54]
    assert press(asked, "=") == {"isovalues": [56]}
    # The server keeps isovalues as 32-bit floats: an echo within float precision shows the ask.
    asked.echoed({**ECHO, "isovalues": [56.000001]})
    assert asked.asked == {}, asked.asked
    asked.echoed({**ECHO, "isovalues": [30]})  # another client of the session moved it since
    assert asked.now()["isovalues"] == [30]


def test_04_an_ask_no_echo_shows_gives_way_after_the_hold():
    clock = Clock()
    asked = AskedSettings(hold_s=2.0, clock=clock)
    asked.echoed(ECHO)
    press(asked, "k")
    asked.echoed(ECHO)  # an echo of something else, still shadows on
    clock.t += 1.9
    assert asked.now()["shadows"] is False
    clock.t += 0.2
    assert asked.now()["shadows"] is True, "refused or overridden: the echo is the truth again"


def test_05_booleans_and_numbers_are_not_the_same():
    asked = AskedSettings(clock=Clock())
    asked.echoed({**ECHO, "jitter": 0})
    asked.ask({"jitter": False})
    asked.echoed({**ECHO, "jitter": 0})
    assert asked.now()["jitter"] is False, "0 is no echo of false"
