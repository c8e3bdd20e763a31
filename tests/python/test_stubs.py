"""The type stubs (segmap/__init__.pyi) list exactly the module's public names and members; every function
and method has a docstring beyond its signature."""
import ast
import inspect
import os

import segmap


def stub_tree():
    path = os.path.join(os.path.dirname(segmap.__file__), "__init__.pyi")
    return ast.parse(open(path).read(), path)


def stub_members(node, classes):
    names = set()
    for b in node.bases:
        if isinstance(b, ast.Name) and b.id in classes:
            names |= stub_members(classes[b.id], classes)
    for item in node.body:
        if isinstance(item, ast.FunctionDef):
            names.add(item.name)
        elif isinstance(item, ast.AnnAssign) and isinstance(item.target, ast.Name):
            names.add(item.target.id)
    return {n for n in names if not n.startswith("_")}


def module_names():
    return {n for n in dir(segmap._segmap) if not n.startswith("_")}


def test_stubs_list_the_modules_names():
    tree = stub_tree()
    stubbed = {n.name for n in tree.body if isinstance(n, (ast.ClassDef, ast.FunctionDef)) and not n.name.startswith("_")}
    assert stubbed == module_names(), f"only in the stubs: {stubbed - module_names()}; only in the module: {module_names() - stubbed}"


def test_stubs_list_every_member():
    classes = {n.name: n for n in stub_tree().body if isinstance(n, ast.ClassDef)}
    for name in module_names():
        obj = getattr(segmap, name)
        if not inspect.isclass(obj) or issubclass(obj, BaseException):
            continue
        real = {a for a in dir(obj) if not a.startswith("_")}
        stubbed = stub_members(classes[name], classes)
        assert stubbed == real, f"{name}: only in the stubs: {stubbed - real}; only in the module: {real - stubbed}"


def documented(doc):
    return len([line for line in (doc or "").splitlines() if line.strip()]) >= 2  # a signature and a sentence


def test_every_function_and_method_is_documented():
    missing = []
    for name in module_names():
        obj = getattr(segmap, name)
        if inspect.isclass(obj):
            if not obj.__doc__:
                missing.append(name)
            for attr, value in vars(obj).items():
                if not attr.startswith("_") and not isinstance(value, property) and callable(value) \
                        and not documented(value.__doc__):
                    missing.append(f"{name}.{attr}")
        elif callable(obj) and not documented(obj.__doc__):
            missing.append(name)
    assert not missing, f"without a docstring: {missing}"
