# `umwelt reproduce --factorial` on Kubernetes as an Indexed Job: pod K of
# N runs shard K/N of every arm's sweep (trials whose number is K mod N) on
# an embedded server in the pod and writes it to /results/shard-K on a
# shared volume; then factorial-merge.yaml joins the shards, runs the
# confirmation on fresh seed sets and writes /results/merged/FACTORIAL.md.
#
#   kubectl apply -f deploy/k8s/factorial-job.yaml
#   kubectl wait --for=condition=complete --timeout=24h job/umwelt-factorial
#   kubectl apply -f deploy/k8s/factorial-merge.yaml
#
# REPS is the runs per setting (the paper's 15). Change N in both places
# (completions, parallelism and SHARDS) together. A failed pod is retried;
# it resumes its shard (--resume).
apiVersion: v1
kind: PersistentVolumeClaim
metadata:
  name: umwelt-factorial-results
  labels:
    app.kubernetes.io/name: umwelt-factorial
spec:
  # Every pod of the Job writes its own directory on it at once.
  accessModes: ["ReadWriteMany"]
  resources:
    requests:
      storage: 5Gi
---
apiVersion: batch/v1
kind: Job
metadata:
  name: umwelt-factorial
  labels:
    app.kubernetes.io/name: umwelt-factorial
spec:
  completionMode: Indexed
  completions: 4
  parallelism: 4
  backoffLimit: 8
  template:
    metadata:
      labels:
        app.kubernetes.io/name: umwelt-factorial
    spec:
      restartPolicy: OnFailure
      securityContext:
        runAsNonRoot: true
        runAsUser: 10001
        runAsGroup: 10001
        fsGroup: 10001
        seccompProfile:
          type: RuntimeDefault
      containers:
        - name: shard
          image: umwelt:latest
          imagePullPolicy: IfNotPresent
          env:
            - name: REPS
              value: "15"
            - name: SHARDS
              value: "4"
          # JOB_COMPLETION_INDEX is set by the Job controller (0 … N-1).
          command: ["/bin/sh", "-c"]
          args:
            - >-
              out=/results/shard-$JOB_COMPLETION_INDEX;
              if [ -d "$out" ]; then resume=--resume; else resume=; fi;
              exec umwelt reproduce --factorial --reps "$REPS" --out "$out"
              --shard "$JOB_COMPLETION_INDEX/$SHARDS" $resume
          resources:
            requests:
              cpu: "2"
              memory: 512Mi
          securityContext:
            allowPrivilegeEscalation: false
            readOnlyRootFilesystem: true
            capabilities:
              drop: ["ALL"]
          volumeMounts:
            - name: results
              mountPath: /results
            - name: tmp
              mountPath: /tmp
            # The working directory, writable (the root file system is not).
            - name: work
              mountPath: /var/lib/umwelt
      volumes:
        - name: results
          persistentVolumeClaim:
            claimName: umwelt-factorial-results
        - name: tmp
          emptyDir: {}
        - name: work
          emptyDir: {}
