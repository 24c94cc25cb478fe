"""uvs's built-in plugins (import package `uvs_plugins`). Each module is declared under the `uvs`
entry-point group in pyproject.toml, exactly as a third-party plugin would be."""
