"""Errors uvs handles: the CLI prints their message as one line (no traceback unless --debug)."""


class UvsError(Exception):
    """Base of handled errors. The message must say what went wrong and what to do."""


class ConfigError(UvsError):
    """A pipeline file or override is invalid. `problems` holds one line per problem."""

    def __init__(self, problems: list[str]):
        self.problems = list(problems)
        super().__init__("\n".join(self.problems))


class PluginError(UvsError):
    """A plugin could not be loaded or registered."""


class DeviceError(UvsError):
    """A device (arm, camera, simulator) failed: the message names the device."""


class DependencyNotInstalled(UvsError):
    """An optional package a plugin needs is missing; the message says what to install."""


class RunAborted(UvsError):
    """A run stopped before converging for a known reason (loss of features, signal, stage error)."""

    def __init__(self, message: str, exit_code: int = 3):
        super().__init__(message)
        self.exit_code = exit_code
