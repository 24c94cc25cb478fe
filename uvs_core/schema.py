"""JSON Schema of the pipeline format, with each stage block a choice among the installed
plugins' Configs (selected by `type`), so editors can complete and check pipeline files."""

from __future__ import annotations

import json
from typing import Any, Literal, Union

from pydantic import Field, create_model

from .config.model import STAGE_BLOCKS, PipelineConfig
from .host import PluginHost


def _block_model(block: str, host: PluginHost):
    registry = host.registry
    choices = []
    for name in registry.names(block):
        cls = registry.get(block, name)
        type_field: Any = (Literal[name], Field(description=f"{block} plugin {name!r}"))  # built at run time
        choices.append(create_model(f"{block}_{name}", __base__=cls.Config,
                                    __doc__=(cls.__doc__ or cls.Config.__doc__ or "").strip() or None,
                                    type=type_field))
    if not choices:
        return PipelineConfig.model_fields[block].annotation
    return choices[0] if len(choices) == 1 else Union[tuple(choices)]


def pipeline_schema(host: PluginHost) -> dict:
    fields: dict[str, Any] = {block: (_block_model(block, host), ...) for block in STAGE_BLOCKS}
    model = create_model("Pipeline", __base__=PipelineConfig, **fields)
    schema = model.model_json_schema()
    schema["$schema"] = "https://json-schema.org/draft/2020-12/schema"
    schema["title"] = "uvs pipeline"
    return schema


def pipeline_schema_text(host: PluginHost) -> str:
    return json.dumps(pipeline_schema(host), indent=2, sort_keys=True) + "\n"


def suite_schema_text() -> str:
    """JSON Schema of `uvs bench` suite files (a random start's options are the arm's, checked
    when the suite is loaded)."""
    from .bench.suite import Suite
    schema = Suite.model_json_schema()
    schema["$schema"] = "https://json-schema.org/draft/2020-12/schema"
    schema["title"] = "uvs benchmark suite"
    return json.dumps(schema, indent=2, sort_keys=True) + "\n"


def schema_files(host: PluginHost) -> dict[str, str]:
    """The files `uvs schema` writes into schemas/, by name."""
    return {"pipeline.schema.json": pipeline_schema_text(host), "suite.schema.json": suite_schema_text()}
