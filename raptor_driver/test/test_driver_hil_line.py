"""arm_emulator hosting the line itself (`simulated_line`, as hil.sh runs it), as processes.

rs485_driver polls through the symlinked topside end; the emulator answers behind the BPM line
at BER 1e-4, reports what it sent, counts the line's bit errors, and removes its link on SIGINT.
"""

from hil_link import NS
from sensor_msgs.msg import JointState


def test_the_arm_emulator_answers_behind_its_own_simulated_line(ros, tmp_path):
    link = tmp_path / 'topside_tty'
    emu = ros.start(
        [
            'arm_emulator',
            *NS,
            '-p',
            'simulated_line:=true',
            '-p',
            'line_ber:=1e-4',
            '-p',
            'line_seed:=5',
            '-p',
            f'topside_link:={link}',
        ]
    )
    ros.spin_until(lambda: 'topside end: /dev/' in ros.log(emu), 20, 'the topside end')
    assert link.is_symlink() and 'behind a simulated line (BER 0.0001)' in ros.log(emu)
    js, sent = [], []
    ros.node.create_subscription(JointState, '/raptor/joint_states', js.append, 1000)
    ros.node.create_subscription(
        JointState, '/raptor/arm_emulator/sent_positions', sent.append, 1000
    )
    diags = ros.status_values('/raptor/arm_emulator')
    drv = ros.start(
        [
            'rs485_driver',
            *NS,
            '-p',
            f'port:={link}',
            '-p',
            'cycle_rate:=50.0',
            '-p',
            'response_timeout:=0.02',
        ]
    )
    ros.spin_until(lambda: len(js) > 50 and len(sent) > 50, 30, 'telemetry through the line')
    ros.spin_until(
        lambda: diags and int(diags[-1]['heartbeats']) > 200, 20, '200 requests answered'
    )
    last = diags[-1]
    assert int(last['line_a_to_b_bytes_delivered']) > 0
    assert int(last['line_b_to_a_bytes_delivered']) > 0
    # About 900 half-bit symbols an exchange at BER 1e-4: some 18 flips by now.
    assert int(last['line_a_to_b_symbol_flips']) + int(last['line_b_to_a_symbol_flips']) > 0
    ros.spin_for(0.3)  # the emulator's reports catch up
    assert {tuple(m.position) for m in js[-20:]} <= {tuple(m.position) for m in sent}
    assert ros.stop(drv) == 0 and ros.stop(emu) == 0, ros.log(emu)
    assert not link.is_symlink(), 'the topside link outlived the emulator'
