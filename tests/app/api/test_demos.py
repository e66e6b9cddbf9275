"""Demonstrations: JSON bodies, uploads (.json, .csv, .npz), limits and malformed files."""

from __future__ import annotations

import io
import json
import zipfile
from collections.abc import Iterator
from typing import Any

import httpx
import numpy as np
import pytest
from fastapi.testclient import TestClient

from app.io.demos import MAX_NPZ_BYTES
from tests.app.api.conftest import MakeClient, create_skill, ok, position_demo, stored


def upload(client: TestClient, skill_id: int, filename: str, data: bytes) -> httpx.Response:
    return client.post(
        f"/api/skills/{skill_id}/demonstrations/upload",
        files={"file": (filename, data, "application/octet-stream")},
    )


def csv_bytes(rows: list[list[float]], header: str = "t,x,y") -> bytes:
    return (header + "\n" + "\n".join(",".join(repr(v) for v in row) for row in rows) + "\n").encode()


def test_add_list_get_delete(client: TestClient) -> None:
    skill = create_skill(client)
    demo = position_demo("first")
    added = ok(client.post(f"/api/skills/{skill['id']}/demonstrations", json={"demonstrations": [demo]}), 201)
    assert [d["name"] for d in added] == ["first"]
    assert added[0]["n_steps"] == 40 and added[0]["duration"] == pytest.approx(1.0)
    assert added[0]["source"] == "api"
    listed = ok(client.get(f"/api/skills/{skill['id']}/demonstrations"))
    assert listed == added
    detail = ok(client.get(f"/api/skills/{skill['id']}/demonstrations/{added[0]['id']}"))
    assert detail["times"] == demo["times"] and detail["values"] == demo["values"]
    assert ok(client.get(f"/api/skills/{skill['id']}"))["n_demonstrations"] == 1
    assert client.delete(f"/api/skills/{skill['id']}/demonstrations/{added[0]['id']}").status_code == 204
    assert ok(client.get(f"/api/skills/{skill['id']}/demonstrations")) == []


def test_unknown_ids_are_404(client: TestClient) -> None:
    skill = create_skill(client)
    other = create_skill(client, "other")
    demo = ok(
        client.post(f"/api/skills/{other['id']}/demonstrations", json={"demonstrations": [position_demo()]}),
        201,
    )[0]
    before = stored(client, skill["id"])
    base = f"/api/skills/{skill['id']}/demonstrations"
    assert client.get(f"{base}/999").status_code == 404
    assert client.get(f"{base}/{demo['id']}").status_code == 404  # another skill's demonstration
    assert client.delete(f"{base}/{demo['id']}").status_code == 404
    assert client.get("/api/skills/999/demonstrations").status_code == 404
    body = {"demonstrations": [position_demo()]}
    assert client.post("/api/skills/999/demonstrations", json=body).status_code == 404
    assert upload(client, 999, "d.csv", csv_bytes([[0, 0, 0], [1, 1, 1]])).status_code == 404
    assert stored(client, skill["id"]) == before


def bad_bodies() -> list[tuple[str, str]]:
    good = position_demo()
    wrong_columns = {**good, "values": [[*row, 0.0] for row in good["values"]]}
    ragged = {**good, "values": [good["values"][0][:1], *good["values"][1:]]}
    short_times = {**good, "times": good["times"][:-1]}
    unsorted = {**good, "times": good["times"][::-1]}
    one_sample = {**good, "times": [0.0], "values": [[0.0, 0.0]]}
    text = json.dumps({"demonstrations": [good]})
    return [
        ("NaN value", text.replace(repr(good["values"][3][1]), "NaN", 1)),
        ("Infinity time", text.replace(repr(good["times"][5]), "Infinity", 1)),
        ("wrong columns", json.dumps({"demonstrations": [wrong_columns]})),
        ("ragged", json.dumps({"demonstrations": [ragged]})),
        ("times and values disagree", json.dumps({"demonstrations": [short_times]})),
        ("times decrease", json.dumps({"demonstrations": [unsorted]})),
        ("one sample", json.dumps({"demonstrations": [one_sample]})),
        ("one good, one bad: none stored", json.dumps({"demonstrations": [good, wrong_columns]})),
        ("strings", text.replace(repr(good["values"][3][1]), '"a"', 1)),
        ("no demonstrations", '{"demonstrations": []}'),
        ("not JSON", "{demonstrations"),
    ]


@pytest.mark.parametrize(("case", "text"), bad_bodies(), ids=[case for case, _ in bad_bodies()])
def test_bad_demonstrations_are_422_and_change_nothing(client: TestClient, case: str, text: str) -> None:
    skill = create_skill(client)
    before = stored(client, skill["id"])
    response = client.post(
        f"/api/skills/{skill['id']}/demonstrations",
        content=text,
        headers={"content-type": "application/json"},
    )
    assert response.status_code == 422, (case, response.text)
    assert response.json()["detail"]
    assert stored(client, skill["id"]) == before


def test_nan_is_named_in_the_validation_error(client: TestClient) -> None:
    skill = create_skill(client)
    text = '{"demonstrations": [{"name": "d", "times": [0, 1], "values": [[0, 0], [1, NaN]]}]}'
    response = client.post(
        f"/api/skills/{skill['id']}/demonstrations",
        content=text,
        headers={"content-type": "application/json"},
    )
    assert response.status_code == 422
    (error,) = response.json()["detail"]
    assert error["loc"] == ["body", "demonstrations", 0, "values", 1, 1]
    assert error["type"] == "finite_number" and error["input"] == "NaN"


def test_upload_csv_json_and_npz(client: TestClient) -> None:
    skill = create_skill(client)
    demo = position_demo()
    rows = [[t, *v] for t, v in zip(demo["times"], demo["values"], strict=True)]
    added = ok(upload(client, skill["id"], "Reach One.CSV", csv_bytes(rows, "time, x, y")), 201)
    assert [d["name"] for d in added] == ["Reach One"] and added[0]["n_steps"] == 40
    stored_demo = ok(client.get(f"/api/skills/{skill['id']}/demonstrations/{added[0]['id']}"))
    np.testing.assert_array_equal(stored_demo["values"], demo["values"])  # repr() round-trips floats

    body = json.dumps({"demonstrations": [position_demo("a"), position_demo("b", 0.5)]}).encode()
    assert [d["name"] for d in ok(upload(client, skill["id"], "two.json", body), 201)] == ["a", "b"]

    for keys in (("times", "values"), ("t", "y")):
        buffer = io.BytesIO()
        arrays: dict[str, Any] = {keys[0]: np.array(demo["times"]), keys[1]: np.array(demo["values"])}
        np.savez(buffer, **arrays)
        added = ok(upload(client, skill["id"], f"arrays-{keys[0]}.npz", buffer.getvalue()), 201)
        assert added[0]["name"] == f"arrays-{keys[0]}" and added[0]["source"] == "api"
    assert len(ok(client.get(f"/api/skills/{skill['id']}/demonstrations"))) == 5


def test_csv_with_a_bom_crlf_and_blank_lines(client: TestClient) -> None:
    skill = create_skill(client)
    data = "\ufefft,x,y\r\n0,0,0\r\n\r\n0.5,1,2\r\n1,2,4\r\n\r\n".encode()
    assert ok(upload(client, skill["id"], "d.csv", data), 201)[0]["n_steps"] == 3


@pytest.mark.parametrize(
    ("data", "message"),
    [
        (b"t,x,y\n0,0,0\n1,1\n", "line 3: 2 columns, but the header has 3"),
        (b"t,x,y\n0,0,0\n1,1,2,3\n", "line 3: 4 columns, but the header has 3"),
        (b"t,x,y\n0,0,0\n1,abc,1\n", "line 3, column 'x': 'abc' is not a number"),
        (b"t,x,y\n0,0,0\n1,1,nan\n", "line 3, column 'y': 'nan' is not a finite number"),
        (b"t,x,y\n0,0,0\n1,inf,1\n", "line 3, column 'x': 'inf' is not a finite number"),
        (b"0,0,0\n1,1,1\n", "line 1: the header's first column must be 't' or 'time'"),
        (b"x,t,y\n0,0,0\n1,1,1\n", "line 1: the header's first column must be 't' or 'time'"),
        (b"t\n0\n1\n", "line 1: the header names no value column"),
        (b"", "the CSV file is empty"),
        (b"t,x,y\n", "no rows of values"),
        (b"t,x,y\n\xff\xfe,1,1\n", "not UTF-8"),
        (b"t,x,y\n0,0,0\n1,1,1\n1,2,2\n", "times must increase strictly"),
        (b"t,x\n0,0\n1,1\n", "must have 2 columns"),  # a 2-D skill: 1 value column is wrong
    ],
)
def test_malformed_csv_is_422_naming_the_line(client: TestClient, data: bytes, message: str) -> None:
    skill = create_skill(client)
    before = stored(client, skill["id"])
    response = upload(client, skill["id"], "bad.csv", data)
    assert response.status_code == 422, response.text
    assert message in response.json()["detail"]
    assert stored(client, skill["id"]) == before


def test_malformed_json_and_npz_uploads_are_422(client: TestClient) -> None:
    skill = create_skill(client)
    before = stored(client, skill["id"])
    nan_json = b'{"demonstrations": [{"name": "d", "times": [0, 1], "values": [[0, 0], [1, NaN]]}]}'
    response = upload(client, skill["id"], "d.json", nan_json)
    assert response.status_code == 422
    assert response.json()["detail"][0]["loc"] == ["body", "file", "demonstrations", 0, "values", 1, 1]
    assert upload(client, skill["id"], "d.json", b"[1, 2").status_code == 422

    def npz(**arrays: Any) -> bytes:
        buffer = io.BytesIO()
        np.savez(buffer, **arrays)
        return buffer.getvalue()

    t, y = np.linspace(0, 1, 5), np.zeros((5, 2))
    cases = {
        "not a zip": b"hello",
        "wrong keys": npz(time=t, value=y),
        "strings": npz(times=t, values=np.array([["a", "b"]] * 5)),
        "objects need pickle": npz(times=t, values=np.array([[1, 2], [3]], dtype=object)),
        "non-finite": npz(times=t, values=np.full((5, 2), np.nan)),
        "wrong shape": npz(times=t, values=np.zeros((5, 3))),
    }
    for case, data in cases.items():
        response = upload(client, skill["id"], "d.npz", data)
        assert response.status_code == 422, (case, response.text)
        assert isinstance(response.json()["detail"], (str, list)), case
    assert stored(client, skill["id"]) == before


def test_unknown_extension_is_415(client: TestClient) -> None:
    skill = create_skill(client)
    before = stored(client, skill["id"])
    for name in ("demo.txt", "demo", "demo.csv.gz"):
        response = upload(client, skill["id"], name, b"t,x,y\n0,0,0\n1,1,1\n")
        assert response.status_code == 415, name
    response = client.post(f"/api/skills/{skill['id']}/demonstrations/upload", json={"demonstrations": []})
    assert response.status_code == 415  # not multipart
    assert stored(client, skill["id"]) == before


def test_missing_file_part_is_422(client: TestClient) -> None:
    skill = create_skill(client)
    response = client.post(
        f"/api/skills/{skill['id']}/demonstrations/upload", files={"other": ("d.csv", b"t,x,y\n")}
    )
    assert response.status_code == 422
    assert "file" in response.json()["detail"]


def test_oversized_bodies_are_413(make_client: MakeClient) -> None:
    client = make_client(simulate=False, max_upload_bytes=2000)
    skill = create_skill(client)
    small = csv_bytes([[0, 0, 0], [1, 1, 1]])
    assert ok(upload(client, skill["id"], "small.csv", small), 201)[0]["n_steps"] == 2
    before = stored(client, skill["id"])
    rows = [[i / 100, i, i] for i in range(200)]
    big = csv_bytes(rows)
    assert len(big) > 2000
    response = upload(client, skill["id"], "big.csv", big)
    assert response.status_code == 413 and "2000 bytes" in response.json()["detail"]

    # without a Content-Length (a chunked body) the limit holds too
    def chunks() -> Iterator[bytes]:
        boundary = b"--b0undary"
        yield boundary + b'\r\nContent-Disposition: form-data; name="file"; filename="big.csv"\r\n\r\n'
        for start in range(0, len(big), 500):
            yield big[start : start + 500]
        yield b"\r\n" + boundary + b"--\r\n"

    response = client.post(
        f"/api/skills/{skill['id']}/demonstrations/upload",
        content=chunks(),
        headers={"content-type": "multipart/form-data; boundary=b0undary"},
    )
    assert response.status_code == 413
    demo = position_demo(n=100)
    response = client.post(f"/api/skills/{skill['id']}/demonstrations", json={"demonstrations": [demo]})
    assert response.status_code == 413  # the JSON route has the same limit
    assert stored(client, skill["id"]) == before


def npy_member(shape: tuple[int, ...], payload: bytes, dtype: str = "<f8") -> bytes:
    """A .npy file whose header declares ``shape`` of ``dtype``, followed by ``payload``."""
    buffer = io.BytesIO()
    header = {"descr": dtype, "fortran_order": False, "shape": shape}
    np.lib.format.write_array_header_1_0(buffer, header)
    return buffer.getvalue() + payload


def npz_of(members: dict[str, bytes]) -> bytes:
    buffer = io.BytesIO()
    with zipfile.ZipFile(buffer, "w", zipfile.ZIP_DEFLATED) as archive:
        for name, data in members.items():
            archive.writestr(name, data)
    return buffer.getvalue()


def test_an_npz_header_declaring_7_tib_is_422_before_any_allocation(client: TestClient) -> None:
    skill = create_skill(client)
    before = stored(client, skill["id"])
    times = npy_member((2,), np.array([0.0, 1.0]).tobytes())
    huge = npy_member((10**12,), b"")  # 8e12 bytes declared, nothing held
    data = npz_of({"times.npy": times, "values.npy": huge})
    assert len(data) < 500  # a few hundred bytes ask numpy for 7 TiB
    response = upload(client, skill["id"], "tiny.npz", data)
    assert response.status_code == 422, response.text
    detail = response.json()["detail"]
    assert "'tiny.npz', member 'values.npy'" in detail and "(1000000000000,)" in detail
    assert f"at most {MAX_NPZ_BYTES} bytes" in detail
    assert stored(client, skill["id"]) == before


@pytest.mark.parametrize(
    ("shape", "payload", "held"),
    [
        ((5, 2), np.zeros(3 * 2).tobytes(), "holds 48 bytes"),
        ((5, 2), np.zeros(7 * 2).tobytes(), "more than that"),
    ],
    ids=["declares more than it holds", "declares less than it holds"],
)
def test_an_npz_member_whose_header_lies_is_422(
    client: TestClient, shape: tuple, payload: bytes, held: str
) -> None:
    skill = create_skill(client)
    times = npy_member((5,), np.linspace(0, 1, 5).tobytes())
    data = npz_of({"times.npy": times, "values.npy": npy_member(shape, payload)})
    response = upload(client, skill["id"], "lies.npz", data)
    assert response.status_code == 422, response.text
    detail = response.json()["detail"]
    assert "'lies.npz', member 'values.npy' declares shape (5, 2) of float64 = 80 bytes but" in detail
    assert held in detail and f"limit {MAX_NPZ_BYTES} bytes" in detail
    assert ok(client.get(f"/api/skills/{skill['id']}/demonstrations")) == []


def test_an_npz_of_objects_is_refused_from_its_header(client: TestClient) -> None:
    skill = create_skill(client)
    times = npy_member((2,), np.array([0.0, 1.0]).tobytes())
    data = npz_of({"times.npy": times, "values.npy": npy_member((2, 2), b"", dtype="|O")})
    detail = ok(upload(client, skill["id"], "o.npz", data), 422)["detail"]
    assert "member 'values.npy' must hold real numbers, it holds object" in detail


@pytest.mark.parametrize(
    ("times", "values", "message"),
    [
        ([-1e308, 1e308], [[0, 0], [1, 1]], "less than or equal to 1000000"),
        ([0.0, 1.0], [[-1e308, 0], [1e308, 1]], "greater than or equal to -1000000"),
        ([0.0, 5e-324], [[0, 0], [1, 1]], "at least 1e-06 s per sample, got a step of 4.94066e-324 s"),
        ([0.0, 7200.0], [[0, 0], [1, 1]], "may last at most 3600 s, it lasts 7200 s"),
    ],
    ids=["times +-1e308", "values +-1e308", "step 5e-324 s", "two hours"],
)
def test_extreme_demonstrations_are_refused_at_the_door(
    client: TestClient, times: list[float], values: list[list[float]], message: str
) -> None:
    skill = create_skill(client)
    before = stored(client, skill["id"])
    body = {"demonstrations": [{"name": "extreme", "times": times, "values": values}]}
    response = client.post(f"/api/skills/{skill['id']}/demonstrations", json=body)
    assert response.status_code == 422, response.text
    assert message in json.dumps(response.json()["detail"])
    rows = [[t, *v] for t, v in zip(times, values, strict=True)]  # the same through a file upload
    response = upload(client, skill["id"], "extreme.csv", csv_bytes(rows))
    assert response.status_code == 422 and "demonstration 0 ('extreme')" in response.json()["detail"]
    assert stored(client, skill["id"]) == before
