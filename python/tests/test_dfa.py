"""ltl_twin.dfa and Dfa: the CLI's automaton, read by proposition names."""

import pytest

import ltl_twin
from conftest import TASK1, TASK2, cli_error, without

PHI2 = "F(p_ob & !p_sp & !p_mh & X F(p_ob & F p_sp & F p_mh & X F(p_ob & p_sp & X F(p_sp & p_mp))))"


def test_the_dfa_of_phi2_has_the_papers_size_and_the_clis_object(cli_json):
    dfa = ltl_twin.dfa(PHI2)
    assert (dfa.states, dfa.edges) == (8, 20)
    assert dfa.propositions == ["p_ob", "p_sp", "p_mh", "p_mp"]
    assert dfa.formula == PHI2
    assert dfa.initial == 0
    assert len(dfa.accepting) == 1
    assert dfa.state_count in (8, 9)
    assert dfa.translate_us > 0
    cli = cli_json("dfa", "--formula", PHI2, "--json")
    assert without(dfa.to_dict(), "translate_us") == without(cli, "translate_us")
    assert "states=8, edges=20" in repr(dfa)


def test_a_trace_is_read_letter_by_letter_as_the_formula_says():
    dfa = ltl_twin.dfa("F(p_mh & p_sp & X F p_mp)")
    after = dfa.step(dfa.initial, {"p_mh", "p_sp"})
    assert after not in dfa.accepting
    assert dfa.step(after, frozenset({"p_mp"})) in dfa.accepting
    assert dfa.step(dfa.initial, []) == dfa.initial
    assert dfa.accepts([{"p_mh", "p_sp"}, set(), ["p_mp"]])
    assert not dfa.accepts([{"p_mp"}, {"p_mh", "p_sp"}])
    assert not dfa.accepts([])
    # Never fails, so it has no rejecting sink; `!a U b` does.
    assert dfa.rejecting_sink is None
    until = ltl_twin.dfa("!a U b")
    assert until.step(0, {"a"}) == until.rejecting_sink
    assert until.states == until.state_count - 1


def test_a_plans_label_trace_is_accepted_by_its_tasks_dfa():
    plan = ltl_twin.plan(TASK2)
    dfa = ltl_twin.dfa(task=TASK2)
    assert dfa.accepts([set(letter) for letter in plan["label_trace"]])
    states = [dfa.initial]
    for letter in plan["label_trace"]:
        states.append(dfa.step(states[-1], letter))
    assert states[1:] == plan["dfa_states"]


def test_the_exports_are_the_clis(cli):
    dfa = ltl_twin.dfa(task=str(TASK1))
    assert dfa.to_dot() == cli("dfa", TASK1, "--format", "dot")[1]
    assert dfa.to_hoa() == cli("dfa", TASK1, "--format", "hoa")[1]
    assert dfa.to_hoa().startswith("HOA: v1")


def test_a_task_file_and_a_task_built_in_code_translate_their_formulas(cli_json):
    task = ltl_twin.Task("F(p & X F q)", {"p": ("meat", "heat"), "q": ("meat", "pers")})
    assert ltl_twin.dfa(task=task).to_dict()["formula"] == "F(p & X F q)"
    cli = cli_json("dfa", TASK1, "--json")
    assert without(ltl_twin.dfa(task=TASK1).to_dict(), "translate_us") == without(cli, "translate_us")


def test_a_letter_with_a_name_the_formula_lacks_or_a_state_out_of_range_is_refused():
    dfa = ltl_twin.dfa("F(a & X F b)")
    with pytest.raises(ltl_twin.InputError, match=r"^`c` is not a proposition of the formula \(its propositions: a, b\)$"):
        dfa.step(0, {"c"})
    with pytest.raises(ValueError, match="state 99: the DFA has states 0 to"):
        dfa.step(99, {"a"})
    with pytest.raises(TypeError, match="not a str"):
        dfa.step(0, "ab")
    with pytest.raises(TypeError, match="not a str"):
        dfa.accepts(["a"])
    with pytest.raises(OverflowError):
        dfa.step(-1, {"a"})


@pytest.mark.parametrize(
    "formula",
    ["F a & G b", "F(a &)", "F a\u200b", "a U", "(" * 300 + "a" + ")" * 300],
)
def test_a_formula_that_does_not_parse_or_is_not_co_safe_raises_the_clis_words_and_caret(cli, formula):
    code, _, stderr = cli("dfa", "--formula", formula)
    assert code == 2
    with pytest.raises(ltl_twin.InputError) as raised:
        ltl_twin.dfa(formula)
    assert str(raised.value) == cli_error(stderr)
    assert "^" in str(raised.value).splitlines()[-1]


def test_a_translation_past_a_budget_raises_budget_error_naming_the_budget(cli):
    eight = " & ".join(f"F q{i}" for i in range(8))
    for flag, keyword, value in [("--max-states", "max_states", 100), ("--max-bdd-nodes", "max_bdd_nodes", 50)]:
        code, _, stderr = cli("dfa", "--formula", eight, flag, value)
        assert code == 2
        with pytest.raises(ltl_twin.BudgetError) as raised:
            ltl_twin.dfa(eight, **{keyword: value})
        assert str(raised.value) == cli_error(stderr)
        assert isinstance(raised.value, ltl_twin.InputError)
    sixteen = " & ".join(f"F q{i}" for i in range(16))
    with pytest.raises(ltl_twin.BudgetError, match="raise --max-table"):
        ltl_twin.dfa(sixteen)


def test_a_budget_of_zero_is_refused_and_one_input_is_asked_for():
    with pytest.raises(ltl_twin.InputError, match=r"^--max-states 0: expected a whole number from 1$"):
        ltl_twin.dfa("F a", max_states=0)
    with pytest.raises(TypeError, match="exactly one"):
        ltl_twin.dfa()
    with pytest.raises(TypeError, match="exactly one"):
        ltl_twin.dfa("F a", task=TASK1)
    with pytest.raises(ltl_twin.InputError, match="cannot read the file"):
        ltl_twin.dfa(task="no/such/task.toml")
