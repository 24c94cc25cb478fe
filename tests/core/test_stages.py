"""One way to give a stage its options: the Config is the generic parameter. A Config in the class
body is refused with the line to write instead; a stage that stays generic can be extended."""

import pytest
from pydantic import Field

from uvs_core.stages import Controller, StageConfig
from uvs_plugins.proportional import Proportional, ProportionalConfig


class GainConfig(StageConfig):
    gain: float = Field(1.0, description="gain")


def test_the_generic_parameter_is_the_config():
    class Gained(Controller[GainConfig]):
        """A controller with a gain."""

        name = "gained"

        def command(self, inputs):
            raise NotImplementedError

    assert Gained.Config is GainConfig and Gained.from_options(gain=2.0).config.gain == 2.0


def test_a_stage_without_options_has_the_empty_config():
    class Plain(Controller):
        """No options."""

        name = "plain"

        def command(self, inputs):
            raise NotImplementedError

    assert Plain.Config is StageConfig


@pytest.mark.parametrize("form", ["nested", "assigned"])
def test_a_config_in_the_class_body_says_what_to_write(form):
    with pytest.raises(TypeError) as raised:
        if form == "nested":
            class Nested(Controller):  # noqa: F841 - the definition is the test
                """Old form."""

                class Config(StageConfig):
                    gain: float = 1.0
        else:
            class Assigned(Controller):  # noqa: F841
                """Old form."""

                Config = GainConfig
    name = "Nested" if form == "nested" else "Assigned"
    assert "give the Config as the generic parameter, not in the class body" in str(raised.value)
    assert f"`class {name}(Controller[{name}Config])`" in str(raised.value)


def test_a_config_in_a_concrete_plugins_subclass_says_to_name_the_generic_class():
    """A plugin that fixed its Config (rls) takes no parameter: the message names the generic
    class it derives from, and the declaration it gives works."""
    from uvs_core.estimation import Estimator
    from uvs_plugins.estimators.rls import RecursiveLeastSquares, RlsConfig

    with pytest.raises(TypeError) as raised:
        class Wider(RecursiveLeastSquares):  # noqa: F841
            Config = RlsConfig
    assert "write `class Wider(RecursiveLeastSquares, Estimator[WiderConfig])`" in str(raised.value)

    class WiderConfig(RlsConfig):
        extra: int = 3

    class Wider(RecursiveLeastSquares, Estimator[WiderConfig]):
        name = "wider_rls"

    assert Wider.Config is WiderConfig and Wider().config.extra == 3 and Wider().config.forgetting == 0.95


def test_a_generic_stage_is_extended_with_more_options():
    class MoreConfig(ProportionalConfig):
        extra: int = Field(3, description="one more option")

    class More(Proportional[MoreConfig]):
        """The proportional law with one more option."""

        name = "more_proportional"

    assert Proportional.Config is ProportionalConfig and More.Config is MoreConfig
    assert More.from_options(gain=2.0, extra=4).config.extra == 4
