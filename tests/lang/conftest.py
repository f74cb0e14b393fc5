import io

import pytest

from recall.lang import Engine


class Prolog:
    """An engine with helpers that return answers as writeq text."""

    def __init__(self) -> None:
        self.engine = Engine()
        self.engine.out = io.StringIO()

    def consult(self, text: str, source: str = "test.pl") -> None:
        self.engine.consult_text(text, source)

    def all(self, query: str) -> list[dict[str, str]]:
        from recall.lang.writer import writeq
        return [{k: writeq(v) for k, v in sol.items()} for sol in self.engine.solve_text(query)]

    def one(self, query: str, var: str = "X") -> str:
        sols = self.all(query)
        assert sols, f"no solution for {query}"
        return sols[0][var]

    def ok(self, query: str) -> bool:
        return bool(self.all(query))

    def output(self) -> str:
        text = self.engine.out.getvalue()
        self.engine.out = io.StringIO()
        return text


@pytest.fixture
def pl() -> Prolog:
    return Prolog()
