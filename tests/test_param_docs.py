"""Each node's parameters have one source, its SPECS.

Its defaults file and its README table are derived from them (python -m
raptor_bringup_scripts.param_docs --write) and kept in step.
"""

from rclpy.parameter import Parameter
import yaml

from raptor_bringup_scripts import param_docs
from raptor_description.ros.params import ParamSpec

SPECS = [
    ParamSpec('rate', 100.0, 'Loop rate [Hz].', min=1.0, max=500.0),
    ParamSpec('mode', 'fast', 'Mode | with a bar.', choices=('fast', 'slow')),
    ParamSpec('limits', [1.5, 2.0], 'Per joint [N m].'),
    ParamSpec('file', '', 'Config file.', read_only=True),
    ParamSpec('topics', Parameter.Type.STRING_ARRAY, 'Topics to record.'),
]


def test_every_derived_file_is_in_step_with_its_specs():
    assert param_docs.out_of_step() == [], (
        'run: python -m raptor_bringup_scripts.param_docs --write'
    )


def test_every_node_with_specs_is_listed_and_its_block_is_in_its_readme():
    for docs in param_docs.NODES:
        assert param_docs.load_specs(docs.specs), docs.node
        assert param_docs.block_pattern(docs.node).search(
            (param_docs.ROOT / docs.readme).read_text()
        ), docs.readme


def test_the_table_and_the_defaults_file_follow_the_specs():
    text = param_docs.table('demo', SPECS)
    assert '| `rate` | `100.0` | 1 .. 500 | Loop rate [Hz]. |' in text
    assert '| `mode` | `fast` | `fast`, `slow` | Mode \\| with a bar. |' in text
    assert "| `file` | `''` |  | Config file. Read only (set at start). |" in text
    assert '| `topics` | unset |  | Topics to record. |' in text
    doc = param_docs.defaults_file('# header\n/**:\n  ros__parameters:\n    stale: 1\n', SPECS)
    assert doc.startswith('# header\n/**:\n')
    assert yaml.safe_load(doc)['/**']['ros__parameters'] == {
        'rate': 100.0,
        'mode': 'fast',
        'limits': [1.5, 2.0],
        'file': '',
    }
    changed = [ParamSpec('rate', 50.0, 'Loop rate [Hz].', min=1.0, max=500.0)] + SPECS[1:]
    assert param_docs.table('demo', changed) != text
