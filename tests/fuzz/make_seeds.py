#!/usr/bin/env python3
"""Writes the hand-made seed corpora of tests/fuzz/corpus/ (run from the
repository root: python3 tests/fuzz/make_seeds.py). Every value is made up
for the fuzzers (no MANNERS-DB content): one valid input per format and a
few near misses, so the fuzzers start inside each parser's accepting paths.
The gate artifact seed lr.json is trained by `grace` on a tiny SYNTHETIC twin
(`grace data synth --seed 1 --scenes-per-robot 10 --out T` then `grace train
gate --data T/annotations.csv --model lr --no-cv --out lr.json`, compacted);
this script leaves corpus/gate_artifact alone."""

import base64
import json
import os
import struct

ROOT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "corpus")

FEATURES = [  # (MANNERS-DB column, snake_case key), core::SceneFeatures() order
    ("Using circle", "using_circle"), ("Using arrow", "using_arrow"),
    ("Number of people", "number_of_people"), ("Number of people in group", "number_of_people_in_group"),
    ("Group radius", "group_radius"), ("Distance to group", "distance_to_group"),
    ("Robot within group?", "robot_within_group"), ("Robot facing group?", "robot_facing_group"),
    ("Robot work radius", "robot_work_radius"), ("Distance to closest human", "distance_to_closest_human"),
    ("Distance to 2nd closest human", "distance_to_2nd_closest_human"),
    ("Distance to 3rd closest human", "distance_to_3rd_closest_human"),
    ("Direction to closest human", "direction_to_closest_human"),
    ("Direction to 2nd closest human", "direction_to_2nd_closest_human"),
    ("Direction to 3rd closest human", "direction_to_3rd_closest_human"),
    ("Direction from closest human to robot", "direction_from_closest_human_to_robot"),
    ("Robot facing closest human?", "robot_facing_closest_human"),
    ("Robot facing 2nd closest human?", "robot_facing_2nd_closest_human"),
    ("Robot facing 3rd closest human?", "robot_facing_3rd_closest_human"),
    ("Closest human facing robot?", "closest_human_facing_robot"),
    ("2nd closest human facing robot?", "2nd_closest_human_facing_robot"),
    ("3d closest human facing robot?", "3rd_closest_human_facing_robot"),
    ("Number of children", "number_of_children"), ("Distance to closest child", "distance_to_closest_child"),
    ("Number of animals", "number_of_animals"), ("Distance to closest animal", "distance_to_closest_animal"),
    ("Number of people sitting/laying in sofa?", "number_of_people_on_sofa"),
    ("Music playing?", "music_playing"), ("Number of agents in scene", "number_of_agents_in_scene"),
]
# A made-up circle scene: two people, no group, no child, no animal.
SCENE = [1, 0, 2, 0, 50, 50, 0, 0, 1.5, 1.2, 2.4, 50, 40, 300, 1000, 200, 1, 0, 0, 1, 0, 0, 0, 50, 0, 50, 1, 0, 2]
MDB_SCORES = ["Vacuum cleaning", "Mopping the floor", "Carry warm food", "Carry cold food", "Carry drinks",
              "Carry small objects (plates, toys)", "Carry big objects (tables, chairs)",
              "Cleaning (Picking up stuff) / Starting conversation"]
PLUS_SCORES = ["vacuum_cleaning", "mopping_the_floor", "carry_warm_food", "carry_cold_food", "carry_drinks",
               "carry_small_objects", "carry_big_objects", "cleaning", "starting_conversation"]
CATEGORIES = ["human_state", "safety", "robot_direction", "working_area", "robot_capability", "robot_proximity",
              "crowd"]


def write(target, name, data):
    d = os.path.join(ROOT, target)
    os.makedirs(d, exist_ok=True)
    with open(os.path.join(d, name), "wb") as f:
        f.write(data if isinstance(data, bytes) else data.encode())


def csv_line(fields):
    out = []
    for f in map(str, fields):
        out.append('"' + f.replace('"', '""') + '"' if any(c in f for c in ',"\r\n') else f)
    return ",".join(out) + "\n"


def fmt(v):
    return repr(float(v)).rstrip("0").rstrip(".") if float(v) != int(v) else str(int(v))


def mannersdb():
    header = ["Stamp"] + [c for c, _ in FEATURES] + MDB_SCORES
    rows = [["101"] + [fmt(v) for v in SCENE] + [2, 3, 4, 4, 5, 4, 2, 3],
            ["101"] + [fmt(v) for v in SCENE] + [1, 2, 4, 5, 5, 3, 2, 4]]
    write("mannersdb_csv", "valid.csv", csv_line(header) + "".join(csv_line(r) for r in rows))
    write("mannersdb_csv", "crlf_quoted.csv",
          (csv_line(header) + csv_line(rows[0])).replace("\n", "\r\n").replace("101", '"1""01"', 1))
    bad = list(rows[1])
    bad[-1] = 7  # a score outside 1..5
    write("mannersdb_csv", "bad_score.csv", csv_line(header) + csv_line(rows[0]) + csv_line(bad))
    write("mannersdb_csv", "unterminated.csv", csv_line(header) + '"101,1,0\n')


def own_formats():
    header = ["scene_id", "robot", "dataset_kind"] + [k for _, k in FEATURES] + PLUS_SCORES + CATEGORIES + [
        "explanation_text", "annotator_id", "synthetic"]
    labels = [0.5, 0, 0.5, 0.5, 1, 0, 0.5]
    row = ["pepper-1", "pepper", "manners-db-plus"] + [fmt(v) for v in SCENE] + [2, 3, 4, 4, 5, 4, 2, 3, 4] + [
        fmt(v) for v in labels] + ["It is not safe, the robot is too close.", "w1", "true"]
    row2 = list(row)
    row2[-3:] = ['A "quoted", multi\nline text', "w2", "true"]
    write("own_csv", "valid.csv", csv_line(header) + csv_line(row) + csv_line(row2))
    mdb_header = ["scene_id", "robot", "dataset_kind"] + [k for _, k in FEATURES] + [
        "vacuum_cleaning", "mopping_the_floor", "carry_warm_food", "carry_cold_food", "carry_drinks",
        "carry_small_objects", "carry_big_objects", "cleaning_or_starting_conversation", "synthetic"]
    write("own_csv", "mannersdb_kind.csv", csv_line(mdb_header) + csv_line(
        ["s1", "", "manners-db"] + [fmt(v) for v in SCENE] + [1, 2, 3, 4, 5, 4, 3, 2, "false"]))
    short = row[:-5]
    write("own_csv", "short_row.csv", csv_line(header) + csv_line(short))

    obj = {"scene_id": "pepper-1", "robot": "pepper", "dataset_kind": "manners-db-plus",
           "features": {k: v for (_, k), v in zip(FEATURES, SCENE)},
           "scores": dict(zip(PLUS_SCORES, [2, 3, 4, 4, 5, 4, 2, 3, 4])),
           "explanation": dict(zip(CATEGORIES, labels)),
           "explanation_text": "The robot is too close.", "annotator_id": "w1", "synthetic": True}
    obj2 = dict(obj, annotator_id="w2", explanation_text="", scores=dict(obj["scores"], cleaning=1))
    write("own_jsonl", "valid.jsonl", json.dumps(obj) + "\n" + json.dumps(obj2) + "\n")
    mdb = {"scene_id": 7, "dataset_kind": "manners-db", "features": obj["features"],
           "scores": dict(zip(mdb_header[3 + 29:-1], [1, 2, 3, 4, 5, 4, 3, 2]))}
    write("own_jsonl", "mannersdb_kind.jsonl", json.dumps(mdb) + "\n")
    bad = dict(obj, features=dict(obj["features"], number_of_people=float("nan")))
    write("own_jsonl", "nan_feature.jsonl", json.dumps(bad) + "\n")


def openai():
    chat = {"id": "x", "object": "chat.completion", "model": "m",
            "choices": [{"index": 0, "message": {"role": "assistant", "content": "C"}, "finish_reason": "length",
                         "logprobs": {"content": [{"token": "C", "logprob": -0.3, "top_logprobs": [
                             {"token": "C", "logprob": -0.3}, {"token": " B", "logprob": -1.6},
                             {"token": "D", "logprob": -2.2}, {"token": "A.", "logprob": -4.0},
                             {"token": "E", "logprob": -5.5}]}]}}]}
    write("openai_chat", "valid.json", json.dumps(chat))
    no_lp = {"choices": [{"message": {"content": "B"}}]}
    write("openai_chat", "no_logprobs.json", json.dumps(no_lp))
    write("openai_chat", "no_choices.json", json.dumps({"error": {"message": "model not found"}}))

    nxt = {"choices": [{"text": " C", "logprobs": {"tokens": [" C"], "token_logprobs": [-0.4],
                                                   "top_logprobs": [{" C": -0.4, " B": -1.5, " D": -2.0, "A": -3.1,
                                                                     " E": -4.2}], "text_offset": [990]}}]}
    write("openai_completions", "next_token.json", b"\xde\x03" + json.dumps(nxt).encode())
    echo = {"choices": [{"text": "...chose answer C", "logprobs": {
        "tokens": ["Answer", ":", " chose", " answer", " C"], "token_logprobs": [None, -0.1, -0.5, -0.2, -1.3],
        "text_offset": [960, 966, 967, 973, 980]}}]}
    write("openai_completions", "echo.json", b"\xd5\x03" + json.dumps(echo).encode())
    no_off = {"choices": [{"text": "", "logprobs": {"token_logprobs": [-0.2, -2.5]}}]}
    write("openai_completions", "echo_no_offsets.json", b"\x00\x00" + json.dumps(no_off).encode())


def l2_records():
    rec = {"model_id": "sim:gpt-4o", "template": "zhang-flan-t5@1", "k": 5,
           "prompt": "Question: how appropriate is it for the robot to vacuum?\nA) 1\nB) 2",
           "created_unix_ms": 1700000000000,
           "topk": {"tokens": [["C", -0.3], [" B", -1.6], ["D", -2.2]], "answer": "C"}}
    write("l2_record", "valid.json", json.dumps(rec))
    write("l2_record", "wrong_key.json", json.dumps(dict(rec, key="00" * 16)))
    write("l2_record", "no_topk.json", json.dumps({k: v for k, v in rec.items() if k != "topk"}))


def replay():
    lines = [{"scene_id": "1", "action": "vacuum_cleaning", "probs": [0.1, 0.2, 0.4, 0.2, 0.1], "model": "sim:x",
              "synthetic": True},
             {"scene_id": 2, "action": "cleaning", "probs": [0, 0, 0, 0.5, 0.5]}]
    write("replay", "valid.jsonl", b"\x01" + "".join(json.dumps(l) + "\n" for l in lines).encode())
    write("replay", "bad_probs.jsonl", b"\x01" + json.dumps(dict(lines[0], probs=[2, 0, 0, 0, 0])).encode() + b"\n")
    header = ["stamp_id", "prompt", "action", "A", "B", "C", "D", "E", "sum of prob"]
    rows = [["1", "Scene text.\nHow appropriate is it for the robot to vacuum?", "Vacuum cleaning",
             0.1, 0.2, 0.3, 0.2, 0.1, 0.9],
            ["1", "Scene text.\nHow appropriate is it for the robot to clean (pick up stuff)?",
             "Cleaning (Picking up stuff) / Starting conversation", 0.2, 0.2, 0.2, 0.2, 0.2, 1.0]]
    write("replay", "results.csv", b"\x00" + (csv_line(header) + "".join(csv_line(r) for r in rows)).encode())


def f32(values):
    return base64.b64encode(struct.pack("<%df" % len(values), *values)).decode()


def autoencoder():
    """A GRACE model for MANNERS-DB (8 slots) with every layer 2 wide: the
    artifact format of common/ml/nn/grace_model.h, a few KB."""
    arch = {"slots": 8, "explanations": True, "variational": False, "input_noise": 0.0, "branch_width": 2,
            "encoder": [2], "latent": 2, "decoder": [2], "score_output": "sigmoid", "alpha": 0.6}
    layers = [("score_branch.0", 2, 8), ("expl_branch.0", 2, 7), ("encoder.0", 2, 5), ("encoder.1", 2, 2),
              ("decoder.0", 2, 3), ("score_head.0", 8, 2), ("expl_head.0", 7, 2)]
    tensors = []
    for i, (name, out, inp) in enumerate(layers):
        w = [((r * inp + c + i) % 7 - 3) / 10.0 for r in range(out) for c in range(inp)]
        tensors.append({"name": name + ".weight", "shape": [out, inp], "data": f32(w)})
        tensors.append({"name": name + ".bias", "shape": [out, 1], "data": f32([0.05 * (r - 1) for r in range(out)])})
    art = {"format": "grace.autoencoder", "version": 1, "model_id": "grace-fuzz-seed", "variant": "grace",
           "dataset_kind": "manners-db", "slots": 8, "architecture": arch,
           "weights": {"encoding": "base64-f32le-rowmajor", "tensors": tensors}}
    write("autoencoder_artifact", "tiny.json", json.dumps(art))
    bad = json.loads(json.dumps(art))
    bad["weights"]["tensors"][0]["shape"] = [3, 8]
    write("autoencoder_artifact", "wrong_shape.json", json.dumps(bad))
    write("autoencoder_artifact", "wrong_version.json", json.dumps(dict(art, version=2)))


if __name__ == "__main__":
    mannersdb()
    own_formats()
    openai()
    l2_records()
    replay()
    autoencoder()
