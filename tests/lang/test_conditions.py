"""The paper's condition language (DESIGN.md §3): lists, not/1, all/3, implications."""


def test_condition_language(pl):
    pl.consult("""
        assembled(peg1). assembled(peg2). assembled(sp1).
        represented_by(sp1, o1). represented_by(peg1, o2).
        defective(o1).
    """)
    assert pl.ok("holds([assembled(peg1), assembled(peg2)])")
    assert not pl.ok("holds([assembled(peg1), assembled(cb1)])")
    assert pl.ok("holds(not(assembled(cb1)))")
    assert pl.ok("holds(all(C, [peg1, peg2], assembled(C)))")
    assert not pl.ok("holds(all(C, [peg1, cb1], assembled(C)))")
    assert pl.ok("holds(all(C, [], assembled(C)))")
    # Fig. 2: every assembled contact must be represented by a non-defective object
    assert not pl.ok("holds(all(C, [sp1, peg1], [assembled(C), represented_by(C, X)] -> [not(defective(X))]))")
    assert pl.ok("holds(all(C, [peg1, peg2], [assembled(C), represented_by(C, X)] -> [not(defective(X))]))")
    # an implication whose antecedent fails holds
    assert pl.ok("holds([assembled(cb1)] -> [fail])")
    assert pl.ok("all(C, [peg1], assembled(C))")
