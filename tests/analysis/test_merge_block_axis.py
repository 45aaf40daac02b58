"""A block as the value of a campaign axis (``capillary.migration: [null, {chi: 0.8}]``,
campaigns/migration.yaml) gets string coordinates in the merged dataset."""

from wetshear.analysis.merge import _axis_coordinate, _index_of


def test_a_block_valued_axis_has_one_label_per_block_and_finds_each_run():
    blocks = [None, {"chi": 0.8}, {"chi": 0.5}, {"chi": 0.8}]
    coord = _axis_coordinate(blocks)
    assert list(coord) == ["None", '{"chi": 0.8}', '{"chi": 0.5}']
    assert [_index_of(coord, b) for b in blocks] == [0, 1, 2, 1]
    assert _index_of(coord, {"chi": 0.8}) == 1  # an equal block (another object)
