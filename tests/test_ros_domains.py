"""The ROS_DOMAIN_ID reservations of tests and benchmarks (nao_common.ros_domains)."""

from nao_common.ros_domains import release_domain_id, reserve_domain_id


def test_a_held_id_is_not_handed_out_and_a_released_one_rests(tmp_path):
    first, handle = reserve_domain_id(tmp_path)
    held = [reserve_domain_id(tmp_path) for _ in range(50)]
    assert first not in {i for i, _ in held}
    release_domain_id(handle)
    # 149 ids are free and rested: the one just released is not among the next ones
    again = [reserve_domain_id(tmp_path, quarantine_s=60.0) for _ in range(149)]
    assert first not in {i for i, _ in again}
    # with none other free it is handed out after all
    last, handle = reserve_domain_id(tmp_path, quarantine_s=60.0)
    assert last == first
    for _, h in held + again + [(last, handle)]:
        release_domain_id(h)
    # rested (no quarantine): any id, the released ones too
    assert 1 <= reserve_domain_id(tmp_path, quarantine_s=0.0)[0] <= 200
