"""The topic and parameter tables of docs/interfaces.md, printed from the topic table and the params files."""

from __future__ import annotations

from tt_common.topics import TOPICS


def markdown_table() -> str:
    rows = ["| topic | type | frame | rate | QoS | producer | consumers |", "|---|---|---|---|---|---|---|"]
    rows += [f"| `{t.name}` | `{t.type}` | {t.frame} | {t.rate} | {t.qos} | {t.producer} | {t.consumers} |"
             for t in TOPICS]
    return "\n".join(rows)


def param_rows(yaml_text: str) -> list[tuple[str, str, str]]:
    """(dotted name, default, comment) of a ROS params file, nested keys joined with dots."""
    rows, stack = [], []
    for line in yaml_text.splitlines():
        body, _, comment = line.partition("#")
        if not body.strip() or ":" not in body:
            continue
        indent = len(body) - len(body.lstrip())
        key, _, value = body.strip().partition(":")
        while stack and stack[-1][0] >= indent:
            stack.pop()
        if value.strip() == "":
            stack.append((indent, key))
            continue
        names = [k for _, k in stack if k not in ("ros__parameters",)][1:]   # drop the node name
        rows.append((".".join(names + [key]), value.strip(), comment.strip()))
    return rows


def param_table(yaml_text: str) -> str:
    lines = ["| parameter | default | meaning |", "|---|---|---|"]
    bar = "\\|"
    lines += [f"| `{n}` | `{v}` | {c.replace('|', bar)} |" for n, v, c in param_rows(yaml_text)]
    return "\n".join(lines)


def interface_tables(config_dir) -> str:
    """The topic table and one parameter table per node, as docs/interfaces.md shows them."""
    from pathlib import Path
    parts = ["### Topics", "", markdown_table(), ""]
    from tt_common.stack import NODES
    for node in (n.executable for n in NODES):
        text = (Path(config_dir) / f"{node}.yaml").read_text()
        parts += [f"### `{node}` parameters (`config/{node}.yaml`)", "", param_table(text), ""]
    return "\n".join(parts).rstrip() + "\n"


if __name__ == "__main__":
    from tt_common.resources import package_share
    print(interface_tables(package_share("config")), end="")
