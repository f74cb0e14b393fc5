import pytest
from product_gen import Spec, kb_text

from recall.kb.load import load_engine
from recall.kb.planning.planner import domain_for, problem_of

TINY = Spec(product="tiny1", problem="tiny1", pegs=1, lower_pins=False, upper_pins=False,
            cross_bar=False, shaft_lever=False, top_plate=False)
MINI = Spec(product="mini1", problem="mini1", pegs=1, upper_pins=False, cross_bar=False,
            shaft_lever=False, top_plate=False)


@pytest.fixture(scope="session")
def product_files(tmp_path_factory):
    d = tmp_path_factory.mktemp("products")
    out = []
    for spec in (TINY, MINI):
        p = d / f"{spec.product}.kb"
        p.write_text(kb_text(spec))
        out.append(str(p))
    return out


@pytest.fixture(scope="session")
def engine():
    """The shipped kb only."""
    return load_engine()


@pytest.fixture(scope="session")
def domain(engine):
    return domain_for(engine)


@pytest.fixture(scope="session")
def small_engine(product_files):
    """The shipped kb plus two small generated products (tiny1, mini1). Their
    component names repeat Cranfield's; component_contacts/2 has no product
    argument, which only adds alternative proofs of the contact condition."""
    return load_engine(product_files)


@pytest.fixture(scope="session")
def small_domain(small_engine):
    return domain_for(small_engine)


@pytest.fixture(scope="session")
def cranfield(engine, domain):
    return problem_of(engine, domain, "cranfield")


@pytest.fixture(scope="session")
def cranfield_plan(domain, cranfield):
    from recall.kb.planning.planner import astar
    init, goal = cranfield
    return astar(domain, init, goal, problem="cranfield")


@pytest.fixture(scope="module")
def training_store(tmp_path_factory):
    """An episode store holding the one episode learned from the paper's training case (Figs. 4-5)."""
    from pathlib import Path

    from recall.kb.episodes.service import learn_and_store, situation_from_file
    from recall.kb.episodes.store import EpisodeStore

    path = tmp_path_factory.mktemp("store") / "episodes.sqlite"
    training = Path(__file__).parents[2] / "kb" / "situations" / "fig4_defective_sp1.kb"
    _, domain, situation = situation_from_file(str(training))
    with EpisodeStore(path) as s:
        learn_and_store(domain, situation, s)
        assert s.count() == 1
        yield s
