"""Run reports: one self-contained HTML page and its Markdown twin for a run, several runs or a sweep.

`collect` reads run folders (through `experiment/layout.py`) into plain data, `tables` and
`figures` turn it into rows of text and PNG bytes, `episode` finds or renders a GIF, `page`
assembles the sections, `render` fills the Jinja2 templates in `templates/`, and `command` is
`swarmgnn report`. Nothing below this package imports it.
"""
