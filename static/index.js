// Landing page: the 3D studio's link and the skill list, from the REST API.
"use strict";

async function getJSON(path) {
  const response = await fetch(path, { headers: { Accept: "application/json" } });
  if (!response.ok) {
    let detail = response.statusText;
    try {
      detail = (await response.json()).detail || detail;
    } catch (_) {
      // not JSON: keep the status text
    }
    throw new Error(`${response.status} ${detail}`);
  }
  return response.json();
}

function cell(text, className) {
  const td = document.createElement("td");
  td.textContent = String(text);
  if (className) td.className = className;
  return td;
}

async function showStudio() {
  const link = document.getElementById("studio-link");
  const status = document.getElementById("studio-status");
  try {
    const info = await getJSON("/api/studio");
    document.getElementById("version").textContent = info.version;
    if (info.viser_url) {
      link.href = info.viser_url;
      link.removeAttribute("aria-disabled");
      status.textContent = `Scene: ${info.scene}`;
    } else {
      status.textContent = "This server runs without the 3D studio.";
    }
  } catch (error) {
    status.textContent = `Cannot reach the studio: ${error.message}`;
  }
}

async function showSkills() {
  const status = document.getElementById("skills-status");
  const table = document.getElementById("skills");
  try {
    const skills = await getJSON("/api/skills");
    const body = table.querySelector("tbody");
    body.replaceChildren(
      ...skills.map((skill) => {
        const row = document.createElement("tr");
        row.append(
          cell(skill.name),
          cell(skill.kind),
          cell(skill.n_demonstrations, "number"),
          cell(skill.n_via_points, "number"),
        );
        return row;
      }),
    );
    table.hidden = skills.length === 0;
    status.textContent = skills.length === 0 ? "No skills yet: create one in the 3D studio or through the API." : "";
    status.hidden = skills.length !== 0;
  } catch (error) {
    status.textContent = `Cannot load the skills: ${error.message}`;
  }
}

showStudio();
showSkills();
