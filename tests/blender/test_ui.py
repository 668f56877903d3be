"""The panel's draw function, run against a layout that records what it draws and checks that every
property and operator it names exists (no window is needed)."""

import importlib


class RecordingLayout:
    def __init__(self, bpy):
        self.bpy, self.labels, self.operators, self.props = bpy, [], [], []
        # icons are renamed between Blender versions: every one used must exist in this one
        self.icons = bpy.types.UILayout.bl_rna.functions["label"].parameters["icon"].enum_items.keys()

    def _same(self, *args, **kwargs):
        return self

    row = column = box = split = _same

    def _check_icon(self, icon='NONE', **kwargs):
        assert icon in self.icons, icon

    def label(self, text="", **kwargs):
        self._check_icon(**kwargs)
        self.labels.append(text)

    def prop(self, data, name, **kwargs):
        self._check_icon(**kwargs)
        assert name in data.bl_rna.properties, name
        self.props.append(name)

    def prop_search(self, data, name, search_data, search_name, **kwargs):
        assert name in data.bl_rna.properties and search_name in search_data.bl_rna.properties
        self.props.append(name)

    def operator(self, idname, **kwargs):
        self._check_icon(**kwargs)
        self.operators.append(idname)
        # real operator properties: setting one that does not exist, or of the wrong type, raises
        return self.bpy.context.window_manager.operator_properties_last(idname)


def draw(bpy, keypose):
    panels = importlib.import_module(keypose.__name__ + ".ui.panels")
    layout = RecordingLayout(bpy)
    panels.draw_keypose(type("Panel", (), {"layout": layout})(), bpy.context)
    return layout


def test_panel_without_an_armature(bpy, keypose, scene):
    assert draw(bpy, keypose).labels == ["Select an armature"]


def test_panel_shows_settings_mapping_and_the_last_result(bpy, kp, keypose, synthetic):
    obj, _, _ = synthetic
    settings = bpy.context.scene.keypose
    settings.method, settings.energy_tau = "energy", 0.2
    obj.keypose.show_mapping = True
    obj.keypose.mapping.hand_l = "LeftElbow"
    layout = draw(bpy, keypose)
    assert {"method", "energy_epsilon", "energy_tau", "target", "hand_l", "foot_r"} <= set(layout.props)
    assert "uniform_interval" not in layout.props  # only the chosen method's parameters
    assert layout.operators == ["keypose.detect", "keypose.clear", "keypose.reduce", "keypose.report"]
    assert "RightWrist (both)" in layout.labels and "(override)" in layout.labels
    detect = bpy.context.window_manager.operator_properties_last("keypose.detect")
    assert abs(detect.tau - 0.2) < 1e-6 and detect.map_hand_l == "LeftElbow"

    assert bpy.ops.keypose.detect(method="energy", tau=0.2) == {'FINISHED'}
    assert bpy.ops.keypose.reduce() == {'FINISHED'}
    # each method keeps its own defaults in the panel, even where two share a parameter name
    defaults = {m: {p.name: p.default for p in cls.params} for m, cls in keypose.core.detectors.DETECTORS.items()}
    assert defaults["semantic"]["epsilon"] != defaults["energy"]["epsilon"]
    assert abs(settings.semantic_epsilon - defaults["semantic"]["epsilon"]) < 1e-6
    assert abs(settings.energy_epsilon - defaults["energy"]["epsilon"]) < 1e-6
    text = " ".join(draw(bpy, keypose).labels)
    assert f"{len(obj.keypose.keyposes)} key poses (energy)" in text
    assert f"keys {obj.keypose.keys_before} → {obj.keypose.keys_after}" in text and "error mean" in text
