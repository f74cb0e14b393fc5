import pytest
from product_gen import Spec, kb_text

from recall.kb.planner import domain_for, load_engine, problem_of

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
    from recall.kb.planner import astar
    init, goal = cranfield
    return astar(domain, init, goal, problem="cranfield")
