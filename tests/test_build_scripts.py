"""The build's single source of truth: gen_model_vars refuses a model description whose value
references, ModelStructure or names would make the C tables wrong."""
from __future__ import annotations

import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "build_scripts"))
import gen_model_vars  # noqa: E402

SOURCE = (ROOT / "modelDescription" / "SRMPlant.xml").read_text()


def generate(tmp_path: Path, text: str) -> None:
    xml = tmp_path / "Model.xml"
    xml.write_text(text)
    gen_model_vars.generate(xml, tmp_path / "gen")


def test_the_plant_description_generates_tables_matching_its_variables(tmp_path):
    generate(tmp_path, SOURCE)
    header = (tmp_path / "gen" / "model_vars.h").read_text()
    assert "#define N_REAL 38" in header and "V_duty_1 = 0," in header and "V_T_e_sq_mean = 37," in header
    assert '#define MODEL_GUID "{f5598414-9886-4a8f-a661-9e8682eb5ac9}"' in header


@pytest.mark.parametrize("change, message", [
    (('valueReference="3" causality="input"', 'valueReference="99" causality="input"'),
     "Real value references must be dense from 0"),
    (('<Unknown index="6" dependencies=""/>', ''), "ModelStructure/Outputs must list the output indices"),
    (('name="T_load"', 'name="duty_1"'), "map to the same C name 'duty_1'"),
    (('<Real unit="V" start="300"/>', '<Real unit="V" start="inf"/>'), "start value of 'U_dc' must be finite"),
])
def test_a_faulty_description_is_refused_with_the_reason(tmp_path, change, message):
    old, new = change
    assert old in SOURCE
    with pytest.raises(gen_model_vars.ModelDescriptionError, match=message):
        generate(tmp_path, SOURCE.replace(old, new, 1))
