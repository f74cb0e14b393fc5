"""The PDDL export's one writer (kb/planning/sexpr.py) and the files it prints.

A tiny reader below turns the text back into nested lists, so that the
checks look at the structure the writer printed rather than at substrings.
"""
import re
import string

from hypothesis import given, settings
from hypothesis import strategies as st

from recall.kb import KB_DIR
from recall.kb.planning.pddl import plan_from_pddl, write_pddl
from recall.kb.planning.planner import domain_for
from recall.kb.planning.sexpr import Block, write

KEYWORDS = {"and", "or", "not", "imply", "forall", "exists", "="}


def read(text):
    """Nested lists of str from s-expression text; fails on unbalanced parentheses."""
    stack = [[]]
    for tok in re.findall(r"[()]|[^\s()]+", text):
        if tok == "(":
            stack.append([])
        elif tok == ")":
            assert len(stack) > 1, "a ')' closes nothing"
            done = stack.pop()
            stack[-1].append(done)
        else:
            stack[-1].append(tok)
    assert len(stack) == 1, "a '(' is never closed"
    return stack[0]


def plain(x):
    """What the writer's text must read back as: a Block is its head and all its lines' items."""
    if isinstance(x, str):
        return x
    if isinstance(x, Block):
        return [plain(y) for y in x.head] + [plain(y) for line in x.lines for y in line]
    return [plain(y) for y in x]


def newlines(x):
    """Line breaks the layout calls for: one before each Block line, one before a closing parenthesis of its own."""
    if isinstance(x, str):
        return 0
    if isinstance(x, Block):
        own = len(x.lines) + (0 if x.hang else 1)
        return own + sum(newlines(y) for y in x.head) + sum(newlines(y) for line in x.lines for y in line)
    return sum(newlines(y) for y in x)


atoms = st.text(alphabet=string.ascii_letters + string.digits + "?-_:=#", min_size=1, max_size=8)
sexps = st.recursive(
    atoms,
    lambda inner: st.one_of(
        st.lists(inner, max_size=4).map(tuple),
        st.builds(Block,
                  head=st.lists(inner, max_size=2).map(tuple),
                  lines=st.lists(st.lists(inner, min_size=1, max_size=3).map(tuple), max_size=3).map(tuple),
                  hang=st.booleans())),
    max_leaves=30)


@settings(max_examples=300, deadline=None)
@given(sexps)
def test_the_writer_reads_back_as_the_same_tree(x):
    text = write(x)
    depth = 0
    for ch in text:
        depth += {"(": 1, ")": -1}.get(ch, 0)
        assert depth >= 0
    assert depth == 0
    assert read(text) == [plain(x)]
    assert text.count("\n") == newlines(x)
    assert not any(line != line.rstrip() for line in text.split("\n"))


def test_the_layout_is_pddl_s():
    action = Block((":action", "go"), ((":parameters", ("?x", "-", "t")), (":effect", ("and", ("at", "?x")))),
                   hang=True)
    dom = Block.of(("define", ("domain", "d")), [(":requirements", ":strips"), Block.of((":predicates",), [("at",)]),
                                                 action])
    assert write(dom) == ("(define (domain d)\n"
                          "  (:requirements :strips)\n"
                          "  (:predicates\n"
                          "    (at)\n"
                          "  )\n"
                          "  (:action go\n"
                          "    :parameters (?x - t)\n"
                          "    :effect (and (at ?x)))\n"
                          ")")
    assert write(()) == "()" and write(("not", ("and",))) == "(not (and))"


def _sections(tree, name):
    return [s for s in tree[2:] if isinstance(s, list) and s and s[0] == name]


def _heads(x):
    """The predicate names a condition or effect uses."""
    if isinstance(x, str) or not x:
        return set()
    if x[0] in ("forall", "exists"):
        return _heads(x[2])
    if x[0] in KEYWORDS:
        return {h for y in x[1:] for h in _heads(y)} - {"="}
    return {x[0]}


def _check_files(dom_path, prob_path, n_actions=None):
    [dom] = read(dom_path.read_text())
    [prob] = read(prob_path.read_text())
    assert dom[0] == "define" and dom[1][0] == "domain" and prob[0] == "define" and prob[1][0] == "problem"
    [preds] = _sections(dom, ":predicates")
    declared = {p[0] for p in preds[1:]}
    actions = _sections(dom, ":action")
    if n_actions is not None:
        assert len(actions) == n_actions
    for a in actions:
        keys = dict(zip(a[2::2], a[3::2]))
        assert set(keys) == {":parameters", ":precondition", ":effect"}, a[1]
        used = _heads(keys[":precondition"]) | _heads(keys[":effect"])
        assert used <= declared, (a[1], used - declared)
    for d in _sections(dom, ":derived"):
        assert _heads(d[1]) | _heads(d[2]) <= declared
    [init] = _sections(prob, ":init")
    [goal] = _sections(prob, ":goal")
    assert {f[0] for f in init[1:]} <= declared and _heads(goal[1]) <= declared
    return dom, prob, actions


def test_the_cranfield_domain_has_one_action_per_task_level_operator(engine, tmp_path):
    ops = domain_for(engine).operators
    assert len(ops) == 14
    dom, prob, actions = _check_files(*write_pddl(engine, "cranfield", str(tmp_path)), n_actions=14)
    assert [a[1] for a in actions] == [op.template.name for op in ops]
    assert ("fresh", "obj_3") in {tuple(f) for f in _sections(prob, ":init")[0][1:]}


def test_the_strips_domain_splits_per_component_and_declares_what_it_uses(engine, tmp_path):
    dom, prob, actions = _check_files(*write_pddl(engine, "cranfield", str(tmp_path), strips=True))
    names = [a[1] for a in actions]
    assert len(names) > 14 and "assemble__sp1__side_plate__cranfield" in names
    assert {n.split("__")[0] for n in names} == {op.template.name for op in domain_for(engine).operators}
    assert _sections(dom, ":constants")


def test_a_recovery_problem_with_a_derived_predicate_reads_back(tmp_path):
    from recall.kb.episodes.service import situation_from_file
    from recall.kb.episodes.situations import write_recovery_pddl
    engine, _, s = situation_from_file(str(KB_DIR / "situations" / "defective_peg.kb"))
    dom, prob, _ = _check_files(*write_recovery_pddl(engine, s, str(tmp_path)), n_actions=14)
    assert _sections(dom, ":derived") and ":derived-predicates" in _sections(dom, ":requirements")[0]


def test_plans_are_read_back_as_operations():
    lines = ["(assemble__sp1__side_plate__cranfield scara gp_1 obj_1 sp1 side_plate cranfield fix_1)",
             "(get_tool scara gp_1 tp_1)", "(noop)", "; cost = 3 (unit cost)", ""]
    assert plan_from_pddl(lines) == ["assemble(scara,gp_1,obj_1,sp1,side_plate,cranfield,fix_1)",
                                     "get_tool(scara,gp_1,tp_1)", "noop"]
