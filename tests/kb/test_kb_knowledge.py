"""The shipped knowledge: names, product structure, frames, agreement with the sim's layout."""
from recall.kb import default_kb_files
from recall.kb.cell_data import layout_facts
from recall.lang import writeq
from recall.lang.frames import frame_store


def q(engine, text):
    return [{k: writeq(v) for k, v in s.items()} for s in engine.solve_text(text)]


def test_default_files_exist():
    import os
    files = default_kb_files()
    assert files and all(os.path.exists(f) for f in files)
    assert files[0].endswith("vocabulary.kb")


def test_seventeen_components_and_precedences(engine):
    comps = q(engine, "mate(cranfield, C, P, _, Prev, _)")
    assert len(comps) == 17
    by = {c["C"]: (c["P"], c["Prev"]) for c in comps}
    assert by["sp1"] == ("side_plate", "[]")
    assert by["cb1"] == ("cross_bar", "[peg1,peg2]")
    assert by["sp2"] == ("side_plate", "[cb1,lv1,peg3,peg4]")
    assert by["p7"] == ("lock_pin", "[peg3]")
    for p in ("p3", "p4", "p5", "p6"):
        assert by[p] == ("lock_pin", "[sp2]")


def test_next_is_inverse_of_prev(engine):
    rows = [(s["C"], s["Prev"], s["Next"]) for s in engine.solve_text("mate(cranfield, C, _, _, Prev, Next)")]
    prev = {writeq(c): {writeq(x) for x in _items(p)} for c, p, _ in rows}
    nxt = {writeq(c): {writeq(x) for x in _items(n)} for c, _, n in rows}
    for c, ps in prev.items():
        for p in ps:
            assert c in nxt[p]
    for c, ns in nxt.items():
        for n in ns:
            assert c in prev[n]


def _items(t):
    from recall.lang.terms import to_list
    return to_list(t)


def test_contacts_symmetric(engine):
    rows = {writeq(s["C"]): {writeq(x) for x in _items(s["L"])}
            for s in engine.solve_text("component_contacts(C, L)") if writeq(s["C"]) in
            {writeq(x["C"]) for x in engine.solve_text("mate(cranfield, C, _, _, _, _)")}}
    for a, bs in rows.items():
        for b in bs:
            assert a in rows[b], (a, b)
    assert rows["sp1"] == {"peg1", "peg2", "peg3", "peg4", "sft1", "cb1", "lv1", "p1", "p2", "p7", "p8"}
    assert rows["peg1"] >= {"p1", "p3", "cb1"}


def test_mate_refs_agree_with_layout(engine):
    poses = {(f[2]): f[4:8] for f in layout_facts(engine) if f[0] == "mate_pose" and f[1] == "cranfield"}
    for s in engine.solve_text("mate(cranfield, C, _, pose(X, Y, Th, Z), _, _)"):
        dx, dy, th, z = poses[writeq(s["C"])][0], poses[writeq(s["C"])][1], poses[writeq(s["C"])][2], poses[writeq(s["C"])][3]
        assert (s["X"], s["Y"], s["Th"], s["Z"]) == (dx, dy, th, z)


def test_stock_and_tools_agree_with_layout(engine):
    facts = layout_facts(engine)
    slots = {(f[1], f[2], f[3]) for f in facts if f[0] == "pallet_stock_slot"}
    stock = {(s["Pal"], s["O"], s["P"]) for s in q(engine, "pallet_stock(_, Pal, O, P)")}
    assert stock == slots          # every problem's stock fills its pallets' slots, and nothing else does
    for s in q(engine, "problem(Pb, _)"):
        mine = {x for x in stock if x in {(t["Pal"], t["O"], t["P"]) for t in
                                          q(engine, f"pallet_stock({s['Pb']}, Pal, O, P)")}}
        pallets = {x[0] for x in mine}
        assert mine == {x for x in slots if x[0] in pallets}
    homes = {(f[1], f[2]) for f in facts if f[0] == "tool_home"}
    assert homes == {(s["T"], s["TP"]) for s in q(engine, "toolplace_home(TP, T)")}


def test_initial_state_and_goal(engine):
    s = q(engine, "initial_state(cranfield, S)")[0]["S"]
    for fact in ("fixture_available(fix_1)", "no_pallet_available(pal_sys)", "pallet_in_system(pal_1,pal_sys)",
                 "part_in_pallet(peg_o5,pal_2)", "part_in_pallet(p_o9,pal_2)", "part_in_pallet(lv_o1,pal_1)",
                 "no_part_available_in_feeder(feeder_sp)", "no_tool_attached(scara)", "robot_free(scara)",
                 "tool_in_magazine(gp_3,tp_3)"):
        assert fact in s
    g = q(engine, "goal_state(cranfield, G), length(G, N)")[0]
    assert g["N"] == "19"


def test_taxonomy_frames(engine):
    fs = frame_store(engine)
    for cls in ("operational_resource", "sensorial_resource", "resource_storage_unit", "robot", "gripper",
                "feeder", "tool_magazine", "presence_sensor", "force_torque_sensor", "assembly_part",
                "assembled_product", "unknown_object", "assembly_component"):
        assert cls in fs.frames
    assert q(engine, "get_value(scara, instance_of, C)") == [{"C": "robot"}]
    assert {"C": "operational_resource"} in q(engine, "get_value(robot, isa, C)")
    assert q(engine, "get_value(peg1, precedences, P)") == [{"P": "[sp1]"}]


def test_fourteen_operators_with_expansions(engine, domain):
    names = {op.name for op in domain.operators}
    assert len(names) == 14
    assert {"assemble_component", "disassemble_component", "feed_part", "store_tool"} <= names
    for op in domain.operators:
        assert op.cost == 1
        assert op.expansion == f"expand_{op.template.name}"
        assert (op.expansion, 2) in engine.preds


def test_fig2_frame_prints_in_fig2_form(engine):
    text = frame_store(engine).show("assemble_component")
    assert "[% Info:" in text and "[% Keep-PC:" in text and "[% Add-C:" in text
    assert "all(C,Prec,assembled(C,Prod,Fix))" in text


def test_operator_taxonomy(engine):
    def abs_of(op):
        return q(engine, f"abstract_operation({op}, A)")[0]["A"]
    assert abs_of("assemble(scara,gp_1,o,sp1,side_plate,cranfield,fix_1)") == "assemble(o,sp1)"
    assert abs_of("disassemble(scara,gp_1,o,sp1,side_plate,cranfield,fix_1)") == "disassemble(o,sp1)"
    assert abs_of("pickup_object(scara,gp_1,o)") == "pick(o)"
    assert abs_of("pick_part_from_feeder(scara,gp_1,o,side_plate,feeder_sp)") == "pick(o)"
    assert abs_of("place_part_in_pallet(scara,gp_3,o,lock_pin,pal_2,pal_sys)") == "place(o)"
    for op in ("feed_pallet(pal_1,pal_sys)", "get_tool(scara,gp_1,tp_1)", "store_tool(scara,gp_1,tp_1)",
               "set_fixture_for_product(fix_1,cranfield)", "putaway_pallet(pal_1,pal_sys)"):
        assert abs_of(op) == "nil"
