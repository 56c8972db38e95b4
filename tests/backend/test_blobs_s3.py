"""The blob store on a real S3-protocol server (moto's server mode) and the folder store, one contract:
whole-object writes, folders, streamed and ranged reads, checksums, sweeps, presigned URLs, readiness."""

from __future__ import annotations

import hashlib
import io
import os
import time

import httpx
import numpy as np
import pytest

from s3server import S3_ENV, bucket_keys, moto_server, new_bucket, s3_client


@pytest.fixture(scope="module")
def endpoint(tmp_path_factory):
    with moto_server(tmp_path_factory.mktemp("moto")) as url:
        yield url


@pytest.fixture
def s3env(monkeypatch):
    for k, v in S3_ENV.items():
        monkeypatch.setenv(k, v)


def _s3_store(tmp_path, endpoint, prefix="kg/test", **kw):
    from kinegraph.blob_stores import open_blob_store
    from kinegraph.settings import Settings

    bucket = new_bucket(endpoint)
    s = Settings(data_dir=tmp_path, blob_url=f"s3://{bucket}/{prefix}", s3_endpoint_url=endpoint,
                 public_base_url="http://kiosk.test:8000", **kw)
    return open_blob_store(s), bucket


@pytest.fixture(params=["folder", "s3"])
def store(request, tmp_path, s3env):
    if request.param == "folder":
        from kinegraph.blobs import BlobStore

        yield BlobStore(tmp_path / "blobs")
    else:
        endpoint = request.getfixturevalue("endpoint")
        b, _bucket = _s3_store(tmp_path, endpoint)
        yield b
        b.close()


def test_the_contract_of_both_stores(store, tmp_path):
    assert store.put("motions/a.npz", b"abc") == "motions/a.npz"
    assert store.get("motions/a.npz") == b"abc" and store.exists("motions/a.npz") and store.size("motions/a.npz") == 3
    store.put("motions/a.npz", b"replaced")
    assert store.get("motions/a.npz") == b"replaced"
    with pytest.raises(KeyError):
        store.get("motions/none.npz")
    with pytest.raises(KeyError):
        store.open("motions/none.npz")
    with pytest.raises(ValueError):
        store.put("../escape", b"x")
    # a streamed write through a temporary file, then one atomic put
    tmp = store.temp_path("captures/c1/chunk")
    tmp.write_bytes(b"chunk-bytes")
    store.put_file("captures/c1/0000000-x.npz", tmp)
    assert not tmp.exists() and store.list("captures/c1") == ["captures/c1/0000000-x.npz"]
    # folders: written whole, replaced whole, listed with their age
    with store.atomic_dir("versions/v1") as d:
        (d / "graph.json").write_bytes(b"{}")
        (d / "package").mkdir()
        (d / "package" / "manifest.json").write_bytes(b'{"blocks": []}')
    with store.atomic_dir("versions/v1") as d:
        (d / "graph.json").write_bytes(b'{"v": 2}')
    assert store.list("versions/v1") == ["versions/v1/graph.json"] and not store.exists("versions/v1/package/manifest.json")
    with pytest.raises(RuntimeError), store.atomic_dir("versions/v2") as d:
        (d / "graph.json").write_bytes(b"half")
        raise RuntimeError("the job died")
    assert not store.exists("versions/v2/graph.json")
    dirs = store.list_dirs("versions")
    assert set(dirs) == {"v1"} and abs(dirs["v1"] - time.time()) < 600
    # a local copy of a folder for a job, gone afterwards
    with store.local_copy("versions/v1") as d:
        assert (d / "graph.json").read_bytes() == b'{"v": 2}'
        kept = d
    if store.kind == "s3":
        assert not kept.exists()
    # seekable reads: slices of a stored motion without reading it whole
    from kinegraph.services.store import StoredNpz
    from kinegraph.motion.io import save_npz
    from kinegraph.motion.types import Motion

    j = np.random.default_rng(0).normal(size=(50, 20, 3)).astype(np.float32)
    buf = io.BytesIO()
    save_npz(Motion.from_joints(j, 30.0, name="m"), buf)
    store.put("motions/m.npz", buf.getvalue())
    with StoredNpz(store.open("motions/m.npz")) as z:
        assert np.array_equal(z.rows("joints", 10, 13), j[10:13])
    store.delete("versions")
    store.delete("motions/none")
    assert store.list_dirs("versions") == {} and not store.exists("versions/v1/graph.json")
    assert store.check()["ok"] is True


def test_s3_large_objects_go_up_in_parts_with_their_checksum_and_come_back_verified(tmp_path, endpoint, s3env):
    store, bucket = _s3_store(tmp_path, endpoint, s3_multipart_bytes=5 * 1024 * 1024)
    data = os.urandom(11 * 1024 * 1024)
    src = store.temp_path("motions/big.npz")
    src.write_bytes(data)
    store.put_file("motions/big.npz", src)
    c = s3_client(endpoint)
    head = c.head_object(Bucket=bucket, Key="kg/test/motions/big.npz", ChecksumMode="ENABLED")
    assert head["ContentLength"] == len(data) and head["Metadata"]["sha256"] == hashlib.sha256(data).hexdigest()
    assert head["ETag"].strip('"').endswith("-3")  # three parts of 5 MiB
    assert store.get("motions/big.npz") == data
    store.put("motions/big-bytes.npz", data[:6 * 1024 * 1024])  # bytes in memory above the threshold: parts too
    head2 = c.head_object(Bucket=bucket, Key="kg/test/motions/big-bytes.npz")
    assert head2["ETag"].strip('"').endswith("-2") and store.get("motions/big-bytes.npz") == data[:6 * 1024 * 1024]
    with store.local_copy("motions/big.npz") as p:
        assert p.read_bytes() == data
    with store.open("motions/big.npz") as f:
        f.seek(7 * 1024 * 1024 + 5)
        assert f.read(100) == data[7 * 1024 * 1024 + 5:7 * 1024 * 1024 + 105]
    # an object whose bytes no longer match its SHA-256 is refused, not served
    from kinegraph.blobs import BlobCorrupt

    c.put_object(Bucket=bucket, Key="kg/test/motions/bad.npz", Body=b"tampered", Metadata={"sha256": "0" * 64})
    with pytest.raises(BlobCorrupt):
        store.get("motions/bad.npz")
    with pytest.raises(BlobCorrupt), store.local_copy("motions/bad.npz"):
        pass
    # only the prefix is the store's: the other objects of the bucket are not listed or deleted
    c.put_object(Bucket=bucket, Key="other/motions/x", Body=b"x")
    store.delete("motions")
    assert bucket_keys(endpoint, bucket) == ["other/motions/x"]


def test_s3_sweep_aborts_stale_multipart_uploads_and_presigned_urls_work(tmp_path, endpoint, s3env):
    store, bucket = _s3_store(tmp_path, endpoint)
    c = s3_client(endpoint)
    up = c.create_multipart_upload(Bucket=bucket, Key="kg/test/motions/killed.npz")
    # (moto dates every upload 2010-11-10, so the age rule itself is not exercised here)
    assert store.sweep_temp(["motions"], max_age_s=0) == 1
    assert c.list_multipart_uploads(Bucket=bucket).get("Uploads", []) == []
    assert up["UploadId"]
    store.put("versions/v/package/b0.bin", b"block-0")
    url = store.presigned_url("versions/v/package/b0.bin", filename="b0.bin", expires_s=60)
    r = httpx.get(url)
    assert r.status_code == 200 and r.content == b"block-0"


def test_s3_readiness_says_what_is_wrong_and_bad_urls_are_refused(tmp_path, endpoint, s3env):
    from kinegraph.blob_stores import open_blob_store
    from kinegraph.settings import Settings, load_settings, SettingsError

    s = Settings(data_dir=tmp_path, blob_url="s3://no-such-bucket-kg/x", s3_endpoint_url=endpoint,
                 public_base_url="http://kiosk.test:8000")
    state = open_blob_store(s).check()
    assert state["ok"] is False and state["kind"] == "s3" and "secret" not in str(state).lower()
    for bad in ("s3://", "gs://bucket/x", "s3:///x"):
        with pytest.raises(SettingsError, match="blob_url|BLOB_URL"):
            load_settings(data_dir=tmp_path, blob_url=bad, public_base_url="http://kiosk.test:8000")
