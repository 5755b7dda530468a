"""The topic selection of mcap_record and live_view: `topics` minus `exclude_topics` (pure)."""

from raptor_bringup_scripts.live import live_view_params
from raptor_bringup_scripts.recording import mcap_record_node
from raptor_bringup_scripts.topic_selection import resolve_all, selection_specs, TopicSelection
from raptor_description.ros.params import UNSET_STRINGS


def test_relative_names_resolve_in_the_namespace_and_empty_ones_are_left_out():
    assert resolve_all(['joint_states', '/tf', ''], '/raptor') == {'/raptor/joint_states', '/tf'}
    assert resolve_all(None, '/raptor') is None


def test_unset_topics_take_all_but_the_excluded():
    every = TopicSelection.of(None, ['rosout'], '/')
    assert every.admits('/raptor/joint_states') and not every.admits('/rosout')
    some = TopicSelection.of(['joint_states', 'effort_cmd'], ['effort_cmd'], '/raptor')
    assert some.admits('/raptor/joint_states')
    assert not some.admits('/raptor/effort_cmd')  # excluded wins
    assert not some.admits('/raptor/twist_cmd') and not some.admits('/joint_states')
    assert not TopicSelection.of([], None, '/').admits('/tf')  # an empty list takes none


def test_both_nodes_declare_the_same_selection_parameters():
    for specs, done in ((mcap_record_node.SPECS, 'recorded'), (live_view_params.SPECS, 'offered')):
        by_name = {s.name: s for s in specs}
        for spec in selection_specs(done):
            assert by_name[spec.name].default is UNSET_STRINGS
            assert by_name[spec.name].read_only
    assert UNSET_STRINGS.kind == 'a list of strings'


def test_an_unset_list_is_declared_with_its_rclpy_type():
    from rclpy.parameter import Parameter

    topics = selection_specs('recorded')[0]
    assert topics.declared_default(Parameter.Type) is Parameter.Type.STRING_ARRAY
    assert topics.allowed() == 'a list of strings'
