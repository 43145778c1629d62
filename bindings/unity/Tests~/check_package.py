#!/usr/bin/env python3
"""Checks the Unity package (bindings/unity) the way Unity's Package Manager would read it, without Unity.

- package.json: valid JSON with the fields Unity requires (a lowercase reverse-domain name, a semantic version equal
  to the project's, displayName, unity "YYYY.N"), and every listed sample's folder present;
- every assembly definition: valid JSON, its name unique and equal to its file's, every reference resolving to an
  assembly definition of the package (by name or GUID:), no cycle; then each is compiled by mcs with exactly what it
  declares: its own folder's scripts, its references' assemblies, the UnityEngine stand-in unless
  noEngineReferences, -unsafe only with allowUnsafeCode. A missing reference or flag fails here as it would in
  Unity;
- the .meta files: every file and folder Unity imports has one (a package installed from git or a tarball is
  read-only: Unity ignores assets without one), each with its own 32-hex GUID, and no .meta without its asset;
- the tarball (--tarball): npm pack's layout (package/...), the package's files with the native plugin
  Plugins/Linux/x86_64/libimucap.so (an ELF shared object) and its import settings, none of the test or build
  folders, and the same .meta rules.
Exit 0 when everything holds; otherwise every failure is printed.
"""

import argparse
import json
import os
import re
import shutil
import subprocess
import sys
import tarfile

failures = []


def fail(message):
    failures.append(message)
    print("FAILED: " + message, file=sys.stderr)


def ignored_by_unity(relative):
    """Unity's importer skips hidden entries and folders ending in ~ (and what is inside them)."""
    for part in relative.split("/"):
        if part.startswith(".") or part.endswith("~"):
            return True
    return False


def check_manifest(root, version):
    path = os.path.join(root, "package.json")
    try:
        with open(path, encoding="utf-8") as f:
            manifest = json.load(f)
    except (OSError, ValueError) as e:
        fail("package.json: " + str(e))
        return None
    name = manifest.get("name", "")
    if not re.fullmatch(r"[a-z0-9][a-z0-9_-]*(\.[a-z0-9][a-z0-9_-]*){2,}", name) or len(name) > 214:
        fail("package.json: name %r is not a lowercase reverse-domain name (org.imucap.unity)" % name)
    if not re.fullmatch(r"\d+\.\d+\.\d+(-[0-9A-Za-z.-]+)?", manifest.get("version", "")):
        fail("package.json: version %r is not a semantic version" % manifest.get("version"))
    elif version and manifest["version"] != version:
        fail("package.json: version %s, the project is %s" % (manifest["version"], version))
    if not isinstance(manifest.get("displayName"), str) or not manifest["displayName"].strip():
        fail("package.json: no displayName")
    if not isinstance(manifest.get("description"), str) or not manifest["description"].strip():
        fail("package.json: no description")
    if not re.fullmatch(r"20\d\d\.\d+", manifest.get("unity", "")):
        fail("package.json: unity %r is not an editor version such as 2021.3" % manifest.get("unity"))
    for sample in manifest.get("samples", []):
        for key in ("displayName", "description", "path"):
            if not sample.get(key):
                fail("package.json: a sample without %s" % key)
        folder = os.path.join(root, sample.get("path", ""))
        if not sample.get("path", "").startswith("Samples~/") or not os.path.isdir(folder):
            fail("package.json: sample folder %r is not a folder under Samples~" % sample.get("path"))
    return manifest


def read_guid(meta_path):
    with open(meta_path, encoding="utf-8") as f:
        text = f.read()
    if not text.startswith("fileFormatVersion: 2\n"):
        fail(meta_path + ": does not start with fileFormatVersion: 2")
    match = re.search(r"^guid: ([0-9a-f]{32})$", text, re.M)
    if not match:
        fail(meta_path + ": no 32-hex guid")
        return None, text
    return match.group(1), text


def check_metas(root, label, include=lambda relative: not ignored_by_unity(relative)):
    """Every imported file and folder has a .meta; every .meta has its asset; GUIDs are unique. Returns the GUIDs
    (guid -> asset path relative to root)."""
    guids = {}
    for directory, folders, files in os.walk(root):
        folders.sort()
        for entry in sorted(folders) + sorted(files):
            full = os.path.join(directory, entry)
            relative = os.path.relpath(full, root).replace(os.sep, "/")
            if not include(relative):
                continue
            if entry.endswith(".meta"):
                if not os.path.exists(full[:-5]):
                    fail("%s: %s has no asset" % (label, relative))
                continue
            meta = full + ".meta"
            if not os.path.isfile(meta):
                fail("%s: %s has no .meta (Unity ignores it in a read-only package)" % (label, relative))
                continue
            guid, text = read_guid(meta)
            if os.path.isdir(full) and "\nfolderAsset: yes\n" not in text:
                fail("%s: %s.meta is not a folder's" % (label, relative))
            if guid in guids:
                fail("%s: %s.meta has the GUID of %s.meta" % (label, relative, guids[guid]))
            elif guid:
                guids[guid] = relative
    return guids


def find_asmdefs(root):
    found = []
    for directory, folders, files in os.walk(root):
        relative = os.path.relpath(directory, root).replace(os.sep, "/")
        folders[:] = sorted(f for f in folders if not f.startswith(".") and f not in ("Tests~", "Build~"))
        for entry in sorted(files):
            if entry.endswith(".asmdef"):
                found.append(os.path.join(directory, entry))
    return found


def check_asmdefs(root, mcs, stand_in, work):
    asmdefs = {}
    for path in find_asmdefs(root):
        relative = os.path.relpath(path, root)
        try:
            with open(path, encoding="utf-8") as f:
                definition = json.load(f)
        except (OSError, ValueError) as e:
            fail(relative + ": " + str(e))
            continue
        name = definition.get("name", "")
        if name != os.path.basename(path)[:-len(".asmdef")]:
            fail("%s: name %r differs from the file's" % (relative, name))
        if name in asmdefs:
            fail("%s: name %r is taken by %s" % (relative, name, asmdefs[name]["relative"]))
            continue
        guid = None
        if os.path.isfile(path + ".meta"):
            guid, _ = read_guid(path + ".meta")
        asmdefs[name] = {"path": path, "relative": relative, "definition": definition, "guid": guid,
                         "folder": os.path.dirname(path)}
    if "Imucap.Runtime" not in asmdefs:
        fail("no Runtime/Imucap.Runtime.asmdef")
    by_guid = {a["guid"]: name for name, a in asmdefs.items() if a["guid"]}

    for name, a in asmdefs.items():
        resolved = []
        for reference in a["definition"].get("references", []):
            target = by_guid.get(reference[5:]) if reference.startswith("GUID:") else reference
            if target not in asmdefs:
                fail("%s: reference %r is no assembly definition of the package" % (a["relative"], reference))
            else:
                resolved.append(target)
        a["references"] = resolved

    # Scripts belong to the nearest assembly definition above them.
    folders = {os.path.normpath(a["folder"]): name for name, a in asmdefs.items()}
    for a in asmdefs.values():
        a["sources"] = []
    for directory, subfolders, files in os.walk(root):
        subfolders[:] = sorted(f for f in subfolders if not f.startswith(".") and f not in ("Tests~", "Build~"))
        for entry in sorted(files):
            if not entry.endswith(".cs"):
                continue
            owner = os.path.normpath(directory)
            while owner not in folders and owner.startswith(os.path.normpath(root)) and owner != os.path.dirname(owner):
                owner = os.path.dirname(owner)
            script = os.path.join(directory, entry)
            if owner not in folders:
                fail("%s: no assembly definition covers it" % os.path.relpath(script, root))
            else:
                asmdefs[folders[owner]]["sources"].append(script)

    # Compile in dependency order, each with only what it declares.
    shutil.rmtree(work, ignore_errors=True)
    os.makedirs(work)
    engine = os.path.join(work, "UnityEngine.dll")
    run_mcs(mcs, ["-target:library", "-out:" + engine, stand_in], "the UnityEngine stand-in")
    built = {}
    visiting = set()

    def build(name):
        if name in built:
            return built[name]
        if name in visiting:
            fail("%s: its references form a cycle" % asmdefs[name]["relative"])
            return None
        visiting.add(name)
        a = asmdefs[name]
        refs = [build(r) for r in a["references"]]
        out = os.path.join(work, name + ".dll")
        args = ["-target:library", "-out:" + out]
        if a["definition"].get("allowUnsafeCode", False):
            args.append("-unsafe")
        if not a["definition"].get("noEngineReferences", False):
            args.append("-r:" + engine)
        args += ["-r:" + r for r in refs if r]
        if not a["sources"]:
            fail("%s: no scripts" % a["relative"])
        ok = run_mcs(mcs, args + a["sources"], a["relative"])
        built[name] = out if ok else None
        visiting.discard(name)
        return built[name]

    for name in sorted(asmdefs):
        build(name)
    return asmdefs


def run_mcs(mcs, args, what):
    result = subprocess.run([mcs, "-nologo", "-warn:4", "-warnaserror"] + args, capture_output=True, text=True)
    if result.returncode != 0:
        fail("%s does not compile with what it declares:\n%s%s" % (what, result.stdout, result.stderr))
        return False
    print("compiled " + what, file=sys.stderr)
    return True


def check_tarball(tarball, source_root, work):
    if not os.path.isfile(tarball):
        fail("no tarball " + tarball + " (build the unity_package target)")
        return
    with tarfile.open(tarball, "r:gz") as archive:
        names = archive.getnames()
        for name in names:
            if name != "package" and not name.startswith("package/"):
                fail("tarball: %s is outside package/" % name)
            if "/Tests~" in name or "/Build~" in name:
                fail("tarball: %s is a test or build file" % name)
        extracted = os.path.join(work, "tarball")
        shutil.rmtree(extracted, ignore_errors=True)
        archive.extractall(extracted)
    package = os.path.join(extracted, "package")
    plugin = "Plugins/Linux/x86_64/libimucap.so"
    for required in ("package.json", "README.md", "Runtime/Imucap.cs", "Runtime/Imucap.Runtime.asmdef",
                     "Samples~/Humanoid/ImucapHumanoid.cs", "Documentation~/index.md", plugin, plugin + ".meta"):
        if not os.path.isfile(os.path.join(package, required)):
            fail("tarball: no package/" + required)
    # The package's own files are the source's, unchanged.
    for directory, folders, files in os.walk(source_root):
        folders[:] = [f for f in folders if not f.startswith(".") and f not in ("Tests~", "Build~")]
        for entry in files:
            if entry.startswith("."):
                continue
            relative = os.path.relpath(os.path.join(directory, entry), source_root)
            shipped = os.path.join(package, relative)
            if not os.path.isfile(shipped):
                fail("tarball: no package/" + relative)
            else:
                with open(shipped, "rb") as a, open(os.path.join(directory, entry), "rb") as b:
                    if a.read() != b.read():
                        fail("tarball: package/%s differs from the source" % relative)
    library = os.path.join(package, plugin)
    if os.path.isfile(library):
        with open(library, "rb") as f:
            header = f.read(18)
        if header[:4] != b"\x7fELF" or header[16] != 3:  # ET_DYN
            fail("tarball: %s is not an ELF shared object" % plugin)
    if os.path.isfile(library + ".meta"):
        _, text = read_guid(library + ".meta")
        for needed in ("PluginImporter:", "Editor: Editor\n    second:\n      enabled: 1",
                       "Standalone: Linux64\n    second:\n      enabled: 1", "OS: Linux", "CPU: x86_64"):
            if needed not in text:
                fail("tarball: the plugin's import settings lack %r" % needed)
    check_metas(package, "tarball")
    try:
        with open(os.path.join(package, "package.json"), encoding="utf-8") as f:
            json.load(f)
    except (OSError, ValueError) as e:
        fail("tarball: package.json: " + str(e))


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--package", required=True, help="the package's folder (bindings/unity)")
    parser.add_argument("--mcs", required=True)
    parser.add_argument("--stand-in", required=True, help="Tests~/UnityEngine.cs")
    parser.add_argument("--work", required=True, help="a scratch folder (emptied)")
    parser.add_argument("--version", default="", help="the project's version, which package.json must carry")
    parser.add_argument("--tarball", default="", help="the built org.imucap.unity-VERSION.tgz")
    args = parser.parse_args()

    root = os.path.abspath(args.package)
    check_manifest(root, args.version)
    guids = check_metas(root, "source")
    print("source: %d assets with .meta files" % len(guids), file=sys.stderr)
    # The sample is copied into the project's Assets on import; its .meta files keep its GUIDs stable.
    samples = os.path.join(root, "Samples~")
    sample_guids = check_metas(samples, "sample", include=lambda r: not os.path.isdir(os.path.join(samples, r)))
    for guid in set(guids) & set(sample_guids):
        fail("the sample's %s.meta has the GUID of %s.meta" % (sample_guids[guid], guids[guid]))
    work = os.path.abspath(args.work)
    asmdefs = check_asmdefs(root, args.mcs, args.stand_in, work)
    print("assembly definitions: " + ", ".join(sorted(asmdefs)), file=sys.stderr)
    if args.tarball:
        check_tarball(args.tarball, root, work)
    if failures:
        print("%d check(s) failed" % len(failures), file=sys.stderr)
        return 1
    print("Unity package: all checks passed", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
