"""A tiny Hugging Face Hub stand-in on loopback, for exercising the real `huggingface_hub` client offline.

It speaks just the part of the Hub HTTP API that `HfApi.create_repo` / `upload_folder` (both the
`hf_xet` pipelined upload and the plain `create_commit` path) and `hf_hub_download` use for model repos:

    POST /api/repos/create                           create a model repo (409 if it exists)
    POST /api/validate-yaml                          README.md front matter check (YAML parse)
    POST /api/models/{repo}/preupload/{rev}          every file gets uploadMode "regular" (no LFS, no Xet)
    POST /api/models/{repo}/commit/{rev}             NDJSON commit: header, file (base64), deletedFile/Folder
    GET  /api/models/{repo}[/revision/{rev}]         repo info (sha, siblings)
    GET  /api/models/{repo}/tree/{rev}[/{path}]      file listing (list_repo_files / list_repo_tree)
    GET  /api/whoami-v2                              the token's user
    HEAD/GET /{repo}/resolve/{rev}/{path}            file metadata (ETag, X-Repo-Commit, Content-Length) / bytes

Each repo's head tree is a plain folder under `root` (`repo_dir("user/name")`); only the `main` branch and its
head commit id are served as revisions. The server listens on 127.0.0.1 on an ephemeral port, answers at most
`max_requests` requests (503 after that) and shuts itself down after `lifetime_s` seconds at the latest.
Every request is recorded in `log` (see `log_text()`, handy in assertion messages).
"""

from __future__ import annotations

import base64
import hashlib
import json
import re
import shutil
import tempfile
import threading
from dataclasses import dataclass, field
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from pathlib import Path
from urllib.parse import parse_qs, unquote, urlsplit

import yaml

__all__ = ["FakeHub", "git_blob_oid"]

_NAME = r"[A-Za-z0-9][A-Za-z0-9._-]{0,95}"
_REPO = rf"(?P<repo>{_NAME}/{_NAME})"
_REV = r"(?P<rev>[^/]+)"
MAX_BODY = 256 * 1024 * 1024  # bytes per request body


def git_blob_oid(data: bytes) -> str:
    """Git's blob id (sha1 of 'blob <size>\\0' + content): what the Hub reports as oid / ETag of regular files."""
    return hashlib.sha1(b"blob %d\0" % len(data) + data).hexdigest()


class HubError(Exception):
    """An error answered the way the Hub does: status, JSON {"error": ...} body and X-Error-* headers."""

    def __init__(
        self, status: int, message: str, code: str | None = None, headers: dict | None = None
    ) -> None:
        super().__init__(message)
        self.status, self.message, self.code, self.headers = status, message, code, headers or {}


@dataclass
class _Repo:
    commits: list[dict] = field(default_factory=list)  # oldest first: {"oid", "parent", "summary", "files"}

    @property
    def head(self) -> str:
        return self.commits[-1]["oid"]


class FakeHub:
    """Context manager running the fake Hub; `endpoint` is the URL to export as HF_ENDPOINT."""

    def __init__(
        self,
        root: str | Path | None = None,
        *,
        token: str = "dummy",
        user: str = "user",
        max_requests: int = 300,
        lifetime_s: float = 300.0,
    ) -> None:
        self._own_root = root is None
        self.root = Path(tempfile.mkdtemp(prefix="fake_hub_")) if root is None else Path(root)
        self.token, self.user = token, user
        self.max_requests, self.lifetime_s = max_requests, lifetime_s
        self.log: list[dict] = []
        self._repos: dict[str, _Repo] = {}
        self._lock = threading.RLock()
        self._server: ThreadingHTTPServer | None = None
        self._thread: threading.Thread | None = None
        self._timer: threading.Timer | None = None
        self._stopping = threading.Event()
        self._stop_lock = threading.Lock()

    # ----- lifecycle --------------------------------------------------------------------------------------
    @property
    def endpoint(self) -> str:
        if self._server is None:
            raise RuntimeError("FakeHub is not running")
        host, port = self._server.server_address[:2]
        return f"http://{host}:{port}"

    def start(self) -> FakeHub:
        hub = self

        class Handler(_Handler):
            pass

        Handler.hub = hub
        server = ThreadingHTTPServer(("127.0.0.1", 0), Handler)
        server.daemon_threads = True
        server.block_on_close = False
        self._server = server
        self._thread = threading.Thread(
            target=server.serve_forever, kwargs={"poll_interval": 0.1}, name="fake-hub", daemon=True
        )
        self._thread.start()
        self._timer = threading.Timer(self.lifetime_s, self.stop)
        self._timer.daemon = True
        self._timer.start()
        return self

    def stop(self) -> None:
        """Stop serving (idempotent; safe from any thread but the server loop's own)."""
        with self._stop_lock:
            if self._stopping.is_set():
                return
            self._stopping.set()
        if self._timer is not None:
            self._timer.cancel()
        if self._server is not None:
            self._server.shutdown()
            self._server.server_close()
        if self._thread is not None:
            self._thread.join(timeout=5)

    def wait_stopped(self, timeout: float) -> bool:
        """Wait until the server loop has ended (by `stop`, max_requests or lifetime_s); True if it has."""
        if self._thread is None:
            return True
        self._thread.join(timeout)
        return not self._thread.is_alive()

    def __enter__(self) -> FakeHub:
        return self.start()

    def __exit__(self, *exc) -> None:
        self.stop()
        if self._own_root:
            shutil.rmtree(self.root, ignore_errors=True)

    # ----- inspection -------------------------------------------------------------------------------------
    def repo_dir(self, repo_id: str) -> Path:
        """Folder holding the head tree of a model repo."""
        return self.root / "models" / repo_id

    def head(self, repo_id: str) -> str | None:
        with self._lock:
            repo = self._repos.get(repo_id)
            return repo.head if repo else None

    def commits(self, repo_id: str) -> list[dict]:
        with self._lock:
            return [dict(c) for c in self._repos[repo_id].commits]

    def log_text(self) -> str:
        lines = [
            f"{e['method']:6} {e['path']} -> {e['status']}" + (f"  ({e['note']})" if e["note"] else "")
            for e in self.log
        ]
        return "fake hub request log:\n  " + ("\n  ".join(lines) if lines else "(no requests)")

    def requests(self, method: str, pattern: str) -> list[dict]:
        """Logged requests with this method whose path matches the regex `pattern`."""
        return [e for e in self.log if e["method"] == method and re.search(pattern, e["path"])]

    # ----- repo state (called by the handler under the lock) --------------------------------------------
    def _files(self, repo_id: str) -> dict[str, Path]:
        base = self.repo_dir(repo_id)
        return {p.relative_to(base).as_posix(): p for p in sorted(base.rglob("*")) if p.is_file()}

    def _repo(self, repo_id: str) -> _Repo:
        repo = self._repos.get(repo_id)
        if repo is None:
            raise HubError(404, f"Repository {repo_id} not found", "RepoNotFound")
        return repo

    def _resolve(self, repo_id: str, rev: str) -> str:
        repo = self._repo(repo_id)
        if unquote(rev) not in ("main", repo.head):
            raise HubError(404, f"Invalid rev id: {unquote(rev)}", "RevisionNotFound")
        return repo.head

    def _create(self, repo_id: str) -> bool:
        if repo_id in self._repos:
            return False
        self.repo_dir(repo_id).mkdir(parents=True, exist_ok=True)
        attrs = b"*.safetensors filter=lfs diff=lfs merge=lfs -text\n"
        (self.repo_dir(repo_id) / ".gitattributes").write_bytes(attrs)
        oid = hashlib.sha1(f"init {repo_id}".encode()).hexdigest()
        self._repos[repo_id] = _Repo([{"oid": oid, "parent": None, "summary": "initial commit", "files": []}])
        return True

    def _commit(self, repo_id: str, rev: str, lines: list[dict]) -> str:
        repo = self._repo(repo_id)
        if unquote(rev) != "main":
            raise HubError(400, f"fake hub only commits to main, got {unquote(rev)!r}", "RevisionNotFound")
        if not lines or lines[0].get("key") != "header":
            raise HubError(400, "commit payload must start with a header line")
        header = lines[0]["value"]
        if header.get("parentCommit") not in (None, repo.head):
            raise HubError(412, f"parentCommit {header['parentCommit']} is not the head {repo.head}")
        adds: dict[str, bytes] = {}
        deletes: list[tuple[str, bool]] = []
        for line in lines[1:]:
            key, value = line.get("key"), line.get("value", {})
            path = _safe_path(value.get("path", ""))
            if key == "file":
                if value.get("encoding") != "base64":
                    raise HubError(400, f"unsupported encoding {value.get('encoding')!r} for {path}")
                adds[path] = base64.b64decode(value["content"], validate=True)
            elif key in ("deletedFile", "deletedFolder"):
                deletes.append((path, key == "deletedFolder"))
            else:  # lfsFile never happens: preupload always answers "regular"
                raise HubError(400, f"fake hub does not support commit operation {key!r} ({path})")
        base = self.repo_dir(repo_id)
        for path, is_folder in deletes:
            target = base / path
            if is_folder and target.is_dir():
                shutil.rmtree(target)
            elif target.is_file():
                target.unlink()
            else:
                raise HubError(404, f"{path} does not exist in {repo_id}", "EntryNotFound")
        for path, data in adds.items():
            target = base / path
            target.parent.mkdir(parents=True, exist_ok=True)
            tmp = target.with_name(target.name + ".fakehub-tmp")
            tmp.write_bytes(data)
            tmp.replace(target)
        digest = hashlib.sha1(repo.head.encode() + header.get("summary", "").encode())
        for path, p in self._files(repo_id).items():
            digest.update(path.encode() + b"\0" + git_blob_oid(p.read_bytes()).encode())
        oid = digest.hexdigest()
        repo.commits.append(
            {"oid": oid, "parent": repo.head, "summary": header.get("summary", ""), "files": sorted(adds)}
        )
        return oid


def _safe_path(path: str) -> str:
    """A repo-relative POSIX path that cannot leave the repo folder."""
    parts = path.split("/")
    if not path or path.startswith("/") or "\\" in path or any(p in ("", ".", "..") for p in parts):
        raise HubError(400, f"invalid path in repo: {path!r}")
    if parts[0] == ".git":
        raise HubError(400, f"invalid path in repo: {path!r}")
    return path


class _Handler(BaseHTTPRequestHandler):
    hub: FakeHub
    protocol_version = "HTTP/1.1"  # keep-alive, as httpx expects; every answer carries Content-Length
    timeout = 30  # seconds a connection may stay idle / a request may take to arrive

    # ----- plumbing -------------------------------------------------------------------------------------
    def log_message(self, format, *args) -> None:  # noqa: A002 (BaseHTTPRequestHandler's signature)
        pass  # the hub keeps its own log

    def do_GET(self) -> None:
        self._dispatch("GET")

    def do_HEAD(self) -> None:
        self._dispatch("HEAD")

    def do_POST(self) -> None:
        self._dispatch("POST")

    def do_PUT(self) -> None:
        self._dispatch("PUT")

    def do_DELETE(self) -> None:
        self._dispatch("DELETE")

    def _dispatch(self, method: str) -> None:
        hub = self.hub
        url = urlsplit(self.path)
        entry = {"method": method, "path": self.path, "status": None, "note": ""}
        with hub._lock:
            hub.log.append(entry)
            over = len(hub.log) > hub.max_requests
        try:
            body = self._read_body()
            if over:
                threading.Thread(target=hub.stop, daemon=True).start()
                raise HubError(503, f"fake hub: more than {hub.max_requests} requests, shutting down")
            status, headers, payload = self._route(method, url.path, parse_qs(url.query), body)
        except HubError as err:
            status, payload = err.status, json.dumps({"error": err.message}).encode()
            headers = {"Content-Type": "application/json", "X-Error-Message": err.message, **err.headers}
            if err.code:
                headers["X-Error-Code"] = err.code
            entry["note"] = err.message
        except Exception as err:  # a bug in the fake: report it to the client and in the log
            status, payload = 500, json.dumps({"error": f"fake hub crashed: {err!r}"}).encode()
            headers = {"Content-Type": "application/json", "X-Error-Message": f"fake hub crashed: {err!r}"}
            entry["note"] = f"crash: {err!r}"
        entry["status"] = status
        self.send_response(status)
        headers.setdefault("Content-Length", str(len(payload)))
        for k, v in headers.items():
            self.send_header(k, v)
        self.end_headers()
        if method != "HEAD":
            self.wfile.write(payload)

    def _read_body(self) -> bytes:
        if self.headers.get("Transfer-Encoding", "").lower() == "chunked":
            raise HubError(411, "fake hub needs a Content-Length (no chunked bodies)")
        n = int(self.headers.get("Content-Length") or 0)
        if n > MAX_BODY:
            self.close_connection = True
            raise HubError(413, f"request body of {n} bytes is over the fake hub's {MAX_BODY}")
        return self.rfile.read(n) if n else b""

    def _check_token(self) -> None:
        expected = f"Bearer {self.hub.token}"
        if self.headers.get("Authorization") != expected:
            raise HubError(401, "Invalid credentials in Authorization header")

    @staticmethod
    def _json(obj, status: int = 200) -> tuple[int, dict, bytes]:
        return status, {"Content-Type": "application/json"}, json.dumps(obj).encode()

    def _body_json(self, body: bytes):
        try:
            return json.loads(body or b"{}")
        except ValueError as err:
            raise HubError(400, f"request body is not JSON: {err}") from err

    # ----- routes ---------------------------------------------------------------------------------------
    def _route(self, method: str, path: str, query: dict, body: bytes) -> tuple[int, dict, bytes]:
        hub = self.hub
        if method == "GET" and path == "/api/whoami-v2":
            self._check_token()
            return self._json(
                {
                    "type": "user",
                    "name": hub.user,
                    "fullname": hub.user,
                    "orgs": [],
                    "auth": {"type": "access_token", "accessToken": {"role": "write"}},
                }
            )
        if method == "POST" and path == "/api/repos/create":
            return self._create_repo(self._body_json(body))
        if method == "POST" and path == "/api/validate-yaml":
            return self._validate_yaml(self._body_json(body))
        routes = [
            (
                "POST",
                rf"/api/models/{_REPO}/preupload/{_REV}",
                lambda m: self._preupload(m["repo"], m["rev"], body),
            ),
            (
                "POST",
                rf"/api/models/{_REPO}/commit/{_REV}",
                lambda m: self._commit(m["repo"], m["rev"], query, body),
            ),
            (
                "GET",
                rf"/api/models/{_REPO}(?:/revision/{_REV})?",
                lambda m: self._repo_info(m["repo"], m["rev"]),
            ),
            (
                "GET",
                rf"/api/models/{_REPO}/tree/{_REV}(?:/(?P<sub>.+))?",
                lambda m: self._tree(m["repo"], m["rev"], unquote(m["sub"] or ""), query),
            ),
            (
                "GET|HEAD",
                rf"/{_REPO}/resolve/{_REV}/(?P<file>.+)",
                lambda m: self._resolve(m["repo"], m["rev"], unquote(m["file"])),
            ),
        ]
        for methods, pattern, handle in routes:
            if method in methods.split("|") and (m := re.fullmatch(pattern, path)):
                return handle(m)
        raise HubError(404, f"fake hub has no route for {method} {path}")

    def _create_repo(self, payload: dict) -> tuple[int, dict, bytes]:
        self._check_token()
        if payload.get("type", "model") not in (None, "model"):
            raise HubError(400, f"fake hub only hosts model repos, not {payload.get('type')!r}")
        name, org = payload.get("name") or "", payload.get("organization") or self.hub.user
        repo_id = f"{org}/{name}"
        if not re.fullmatch(f"{_NAME}/{_NAME}", repo_id):
            raise HubError(400, f"invalid repo id {repo_id!r}")
        url = f"{self.hub.endpoint}/{repo_id}"
        with self.hub._lock:
            created = self.hub._create(repo_id)
        if not created:
            return self._json({"error": "You already created this model repo", "url": url}, 409)
        return self._json({"url": url, "name": repo_id, "id": repo_id})

    def _validate_yaml(self, payload: dict) -> tuple[int, dict, bytes]:
        content = payload.get("content", "")
        m = re.match(r"^---\s*\n(.*?)\n---\s*(\n|$)", content, re.DOTALL)
        if m is None:
            return self._json({"errors": [], "warnings": [{"message": "empty or missing yaml metadata"}]})
        try:
            meta = yaml.safe_load(m.group(1))
        except yaml.YAMLError as err:
            return self._json({"errors": [{"message": f"invalid YAML: {err}"}], "warnings": []}, 400)
        if not isinstance(meta, dict):
            return self._json(
                {"errors": [{"message": "metadata must be a YAML mapping"}], "warnings": []}, 400
            )
        return self._json({"errors": [], "warnings": []})

    def _preupload(self, repo_id: str, rev: str, body: bytes) -> tuple[int, dict, bytes]:
        self._check_token()
        payload = self._body_json(body)
        with self.hub._lock:
            self.hub._resolve(repo_id, rev)
            existing = self.hub._files(repo_id)
            files = []
            for f in payload.get("files", []):
                path = _safe_path(f.get("path", ""))
                oid = git_blob_oid(existing[path].read_bytes()) if path in existing else None
                files.append({"path": path, "uploadMode": "regular", "shouldIgnore": False, "oid": oid})
        return self._json({"files": files, "commitOid": self.hub.head(repo_id)})

    def _commit(self, repo_id: str, rev: str, query: dict, body: bytes) -> tuple[int, dict, bytes]:
        self._check_token()
        if query.get("create_pr") == ["1"]:
            raise HubError(400, "fake hub does not support pull requests (create_pr=1)")
        if "ndjson" not in self.headers.get("Content-Type", ""):
            raise HubError(
                400, f"commit needs application/x-ndjson, got {self.headers.get('Content-Type')!r}"
            )
        try:
            lines = [json.loads(line) for line in body.splitlines() if line.strip()]
        except ValueError as err:
            raise HubError(400, f"commit payload is not NDJSON: {err}") from err
        with self.hub._lock:
            oid = self.hub._commit(repo_id, rev, lines)
        url = f"{self.hub.endpoint}/{repo_id}/commit/{oid}"
        return self._json({"success": True, "commitOid": oid, "commitUrl": url, "pullRequestUrl": None})

    def _repo_info(self, repo_id: str, rev: str | None) -> tuple[int, dict, bytes]:
        with self.hub._lock:
            sha = self.hub._resolve(repo_id, rev or "main")
            siblings = [{"rfilename": p} for p in self.hub._files(repo_id)]
        info = {
            "_id": repo_id,
            "id": repo_id,
            "modelId": repo_id,
            "author": repo_id.split("/")[0],
            "sha": sha,
            "private": False,
            "disabled": False,
            "gated": False,
            "downloads": 0,
            "likes": 0,
            "library_name": "lerobot",
            "tags": [],
            "siblings": siblings,
        }
        return self._json(info)

    def _tree(self, repo_id: str, rev: str, sub: str, query: dict) -> tuple[int, dict, bytes]:
        recursive = query.get("recursive", ["false"])[0].lower() in ("1", "true")
        with self.hub._lock:
            self.hub._resolve(repo_id, rev)
            files = self.hub._files(repo_id)
        prefix = f"{_safe_path(sub)}/" if sub else ""
        entries, folders = [], set()
        for path, p in files.items():
            if not path.startswith(prefix):
                continue
            rest = path[len(prefix) :]
            if not recursive and "/" in rest:
                folders.add(prefix + rest.split("/", 1)[0])
                continue
            if recursive:
                parts = rest.split("/")[:-1]
                folders.update(prefix + "/".join(parts[: i + 1]) for i in range(len(parts)))
            data = p.read_bytes()
            entries.append({"type": "file", "path": path, "size": len(data), "oid": git_blob_oid(data)})
        if sub and not entries and not folders:
            raise HubError(404, f"{sub} does not exist on main", "EntryNotFound")
        dirs = [
            {"type": "directory", "path": d, "oid": hashlib.sha1(d.encode()).hexdigest(), "size": 0}
            for d in folders
        ]
        return self._json(sorted(dirs, key=lambda e: e["path"]) + entries)

    def _resolve(self, repo_id: str, rev: str, filename: str) -> tuple[int, dict, bytes]:
        with self.hub._lock:
            sha = self.hub._resolve(repo_id, rev)
            files = self.hub._files(repo_id)
            filename = _safe_path(filename)
            if filename not in files:  # the commit id lets the client cache the file's absence
                msg = f"{filename} does not exist on {unquote(rev)}"
                raise HubError(404, msg, "EntryNotFound", {"X-Repo-Commit": sha})
            data = files[filename].read_bytes()
        headers = {
            "Content-Type": "application/octet-stream",
            "ETag": f'"{git_blob_oid(data)}"',
            "X-Repo-Commit": sha,
            "Accept-Ranges": "bytes",
        }
        status = 200
        if m := re.fullmatch(r"bytes=(\d+)-(\d*)", self.headers.get("Range", "")):
            start = int(m[1])
            end = min(int(m[2]) if m[2] else len(data) - 1, len(data) - 1)
            if start >= len(data):
                raise HubError(416, f"range start {start} is past the end ({len(data)} bytes)")
            headers["Content-Range"] = f"bytes {start}-{end}/{len(data)}"
            data, status = data[start : end + 1], 206
        return status, headers, data
