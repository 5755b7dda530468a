"""Time/Duration conversions: nanoseconds, seconds and (sec, nanosec) agree."""

from builtin_interfaces.msg import Duration, Time

from raptor_description.ros.stamps import from_ns, from_s, to_ns, to_s


def test_conversions_round_trip():
    t = Time(sec=1797449716, nanosec=579426621)
    assert to_ns(t) == 1797449716579426621 and from_ns(to_ns(t)) == (t.sec, t.nanosec)
    assert abs(to_s(Duration(sec=0, nanosec=10_000_000)) - 0.01) < 1e-15
    assert from_s(2.5) == (2, 500_000_000)
    assert from_s(0.9999999999) == (0, 999_999_999)  # never a nanosec of 1e9
